//! Types every inhand process shares: the frames and their layouts, the run's definition, the
//! component runtime and its iceoryx2 transport, the hand model and its kinematics, the
//! scenario a simulator sets up, and the configuration types.

pub mod component;
pub mod config;
pub mod contract;
pub mod exit;
pub mod frames;
pub mod futex_event;
pub mod gravity;
pub mod hand;
pub mod layout;
pub mod log;
pub mod logging;
pub mod object;
pub mod placement;
pub mod ports;
pub mod run;
pub mod runtime;
pub mod scenario;
pub mod service;
pub mod task;
pub mod transport;
pub mod validate;

pub use component::{Component, Engine};
pub use run::{Episode, EpisodeArgs, Fault, Placement, Run, RunOptions};

/// The iceoryx2 version every process (Rust or Python) must run.
pub const ICEORYX2_VERSION: &str = "0.10.0";
