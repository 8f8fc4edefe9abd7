//! The component runtime every inhand process runs on, in layers: the protocol
//! (`inhand-protocol`: the run's graph, the frames' layouts, the services' names, exit
//! statuses), the transport (`inhand-transport`: iceoryx2 with inhand's futex events, ports
//! opened from the graph), the roles (`inhand-roles`: source, stage and sink, their one
//! lifecycle, their peers and in-memory driver), and here the run's definition ([`run`]: every
//! option of an episode, validated once), the component binaries' `main` ([`exit`]), the
//! contract and the episode log. The lower layers are re-exported under their module names,
//! so a component links this one crate.
//!
//! The `clap` feature adds the command line: the run options' clap derives, the component
//! binaries' `main` and the contract (which lists those options). Binaries turn it on; a
//! library linking the runtime need not.

#[cfg(feature = "clap")]
pub mod contract;
pub mod controller_choice;
pub mod exit;
pub mod log;
pub mod logging;
pub mod provenance;
pub mod run;

pub use inhand_protocol::{layout, topology};
pub use inhand_roles::{lifecycle, memory, peer, placement, sink, source, stage};
pub use inhand_transport::{futex_event, port_set, ports, service, transport, with_service};

pub use controller_choice::ControllerChoice;
pub use inhand_frames::{Component, Engine};
pub use inhand_model::Episode;
pub use run::{EpisodeArgs, Fault, Placement, Run, RunOptions, Settings};
