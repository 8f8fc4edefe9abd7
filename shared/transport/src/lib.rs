//! The transport of inhand's frames: iceoryx2 under the names the protocol gives
//! (`inhand-protocol`). [`ports`] says what a component talks to (receive, publish, ring,
//! wait) whatever carries the frames; [`transport`] implements it on iceoryx2 (one node per
//! process, a wake-up event per component); [`port_set`] opens a component's ports from the
//! run's topology; [`service`] and [`futex_event`] are inhand's own iceoryx2 service type,
//! whose wake-ups are futexes.

pub mod futex_event;
pub mod port_set;
pub mod ports;
pub mod service;
pub mod transport;

pub use ports::TransportError;
