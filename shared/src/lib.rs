//! Types every inhand process shares: the frames and their layouts, the hand model and its
//! kinematics, and the configuration types.

pub mod config;
pub mod episode;
pub mod frames;
pub mod hand;
pub mod layout;
pub mod logging;
pub mod object;
pub mod task;
pub mod transport;
pub mod validate;

/// The iceoryx2 version every process (Rust or Python) must run.
pub const ICEORYX2_VERSION: &str = "0.10.0";
