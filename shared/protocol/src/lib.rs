//! The protocol of an inhand run as values, below any transport: the run's graph
//! ([`topology`]: every stream, its frame, producer and consumers, and when each is woken),
//! the frames' layouts ([`layout`]), the names and sizes of the run's services and the run id
//! rules ([`naming`]), and what a component's exit status means ([`exit`]). The transport
//! (`inhand-transport`) opens what these name; the roles (`inhand-roles`) follow them.

pub mod exit;
pub mod layout;
pub mod naming;
pub mod topology;

pub use exit::{Classify, ExitKind};
pub use naming::{RunIdError, run_tag, validate_run_id};
