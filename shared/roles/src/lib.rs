//! The roles of an inhand run's components, written once over the transport's ports:
//! the [`source`] owns the clock (the simulator), a [`stage`] answers each input (the noise
//! injector, the controller; [`stage::link`] is the controller pulled rather than driven,
//! for loops that are not the runtime's), the [`sink`] joins the streams by cycle (the
//! recorder). Each goes through the one [`lifecycle`]: its ports from the topology, what it
//! builds, the handshake with its [`peer`]s, its loop. [`memory`] drives the same loops over
//! in-memory ports, for tests; [`placement`] moves a loop to the core the launcher named.

pub mod lifecycle;
pub mod memory;
pub mod peer;
pub mod placement;
pub mod sink;
pub mod source;
pub mod stage;

pub use lifecycle::{Role, RunContext, run_role};
