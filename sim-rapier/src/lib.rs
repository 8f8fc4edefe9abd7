//! The rapier3d simulator of inhand: the hand and object scene and the episode's phases.

mod episode;
pub mod process;
mod scene;

pub use episode::Simulation;
pub use inhand_model::hand::pregrasp_posture;
pub use scene::{Scene, SceneError, Sensed, SimSettings};
