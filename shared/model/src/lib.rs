//! The model of an episode: the hand (its URDF, chains and kinematics), the tasks, the
//! objects, gravity, the configuration and the scenario a simulator sets up. Pure: no IPC,
//! no clock.

pub mod brief;
pub mod config;
pub mod episode;
pub mod gravity;
pub mod hand;
pub mod object;
pub mod scenario;
pub mod task;

pub use episode::Episode;
