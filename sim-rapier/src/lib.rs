//! The rapier3d simulator of inhand: the hand and object scene, run through the episode every
//! engine shares.

pub mod process;
mod scene;

pub use inhand_engine::Sensed;
pub use inhand_model::hand::pregrasp_posture;
pub use scene::{Scene, SceneError, SimSettings};

/// One episode on rapier.
pub type Simulation = inhand_engine::Simulation<Scene>;
