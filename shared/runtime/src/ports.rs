//! The ports a component talks to, whatever carries the frames: where frames arrive, where
//! they go, and how a component waits. The transport implements them on iceoryx2; the
//! runtime's in-memory driver implements them for unit tests.

use crate::run::RunIdError;
use inhand_frames::component::{Component, Engine, process_names};
use std::time::{Duration, Instant};

/// Where frames of one stream arrive.
pub trait Receive<T> {
    /// The next frame, if one is waiting.
    fn take(&self) -> Result<Option<T>, TransportError>;
}

/// Where frames of one stream go.
pub trait Publish<T> {
    /// Sends `frame` and wakes those of the stream's consumers that are in `wake`.
    fn publish(&self, frame: T, wake: &[Component]) -> Result<(), TransportError>;
}

/// A component's wake-up: blocks until a producer notifies it, and looks for dead peers.
pub trait Waiter {
    /// The clock deadlines are measured on.
    fn now(&self) -> Instant;
    /// Blocks until woken or `timeout` has passed (spinning, returns at once).
    fn wait(&self, timeout: Duration) -> Result<(), TransportError>;
    /// [`TransportError::PeerDied`] when a component of the run died.
    fn check_peers(&self) -> Result<(), TransportError>;
    /// CLOCK_MONOTONIC for the frames' latency stamps.
    fn stamp_ns(&self) -> u64;
}

/// Errors of the transport; messages name the service and iceoryx2's reason.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TransportError {
    #[error(transparent)]
    BadRunId(#[from] RunIdError),
    #[error("iceoryx2 {what}: {reason}")]
    Iceoryx { what: String, reason: String },
    #[error("{} died (its iceoryx2 node is dead)", process_names(.dead, *.sim))]
    PeerDied { dead: Vec<Component>, sim: Engine },
    #[error(
        "frame layout mismatch on {service}: this process speaks {ours}, the run's peers speak {theirs}: every process of a run must be built from the same frames (rebuild them together)"
    )]
    LayoutMismatch { service: String, ours: String, theirs: String },
}
