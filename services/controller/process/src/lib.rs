//! The controller process's library: the pure controller as a stage of the control path
//! (`ControllerStage`), and the player of a recorded episode's commands (`CommandPlayer`).

mod player;
mod process;

pub use player::{CommandPlayer, PlayError};
pub use process::ControllerStage;
