//! The component runtime every inhand process runs on: the run's definition and options,
//! the run's graph (`topology`), the iceoryx2 transport (with inhand's own futex-event
//! service type), ports, the three roles — `source` (owns the clock), `stage` (answers each
//! input), `sink` (joins the streams by cycle) — with their handshake and peer errors
//! (`peer`) and their in-memory driver (`memory`), exit statuses, the contract, the frames'
//! layouts and the episode log. The frames are `inhand-frames`, the model `inhand-model`.
//!
//! The `clap` feature adds the command line: the run options' clap derives, the component
//! binaries' `main` and the contract (which lists those options). Binaries turn it on; a
//! library linking the runtime need not.

#[cfg(feature = "clap")]
pub mod contract;
pub mod controller_choice;
pub mod exit;
pub mod futex_event;
pub mod layout;
pub mod log;
pub mod logging;
pub mod memory;
pub mod peer;
pub mod placement;
pub mod ports;
pub mod run;
pub mod service;
pub mod sink;
pub mod source;
pub mod stage;
pub mod topology;
pub mod transport;

pub use controller_choice::ControllerChoice;
pub use inhand_frames::{Component, Engine};
pub use inhand_model::Episode;
pub use run::{EpisodeArgs, Fault, Placement, Run, RunOptions, Settings};
