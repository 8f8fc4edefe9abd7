//! The MuJoCo simulator of inhand, in Rust: the hand and object scene on MuJoCo 3.17.0 (the
//! mujoco-rs crate), run through the episode every engine shares. Built without its `mujoco`
//! feature it holds only [`NOT_BUILT`], what its binary says instead of running.

#[cfg(feature = "mujoco")]
pub mod process;
#[cfg(feature = "mujoco")]
mod scene;

#[cfg(feature = "mujoco")]
pub use scene::{Scene, SceneError};

/// The one line a build without MuJoCo answers every invocation with (exit 2).
pub const NOT_BUILT: &str = "inhand-sim-mujoco: built without MuJoCo; set it up with `bash scripts/setup-mujoco.sh`, \
     then `cargo build --release --workspace --features inhand-sim-mujoco/mujoco`";

/// The flag that asks the binary for MuJoCo's version and nothing else (the launcher's check
/// before it starts a run).
pub const VERSION_FLAG: &str = "--mujoco-version";

/// One episode on MuJoCo.
#[cfg(feature = "mujoco")]
pub type Simulation = inhand_engine::Simulation<Scene>;

/// The MuJoCo library's version string.
#[cfg(feature = "mujoco")]
pub fn mujoco_version() -> &'static str {
    mujoco_rs::mujoco_version()
}
