//! The ports a component talks to, whatever carries the frames: where frames arrive, where
//! they go, and how a component waits. The transport implements them on iceoryx2; the
//! runtime's in-memory driver implements them for unit tests.

use inhand_frames::component::{Component, Engine, process_names};
use inhand_frames::validate::RejectCounts;
use inhand_frames::{FrameHeader, GroundTruth, JointCommand, Phase, RejectionReport, SimState};
use inhand_protocol::RunIdError;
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

/// Wakes one component without a frame (the batch doorbell, the start-up hello).
pub trait Ring {
    fn ring(&self) -> Result<(), TransportError>;
}

/// A component's wake-up: blocks until a producer notifies it, and looks for dead peers.
pub trait Waiter {
    /// The clock deadlines are measured on.
    fn now(&self) -> Instant;
    /// Blocks until woken or `timeout` has passed (spinning, returns at once).
    fn wait(&self, timeout: Duration) -> Result<(), TransportError>;
    /// Forgets the notifications that have come (a loop that reads on its own schedule).
    fn drain(&self) -> Result<(), TransportError>;
    /// Sleeps (or, with `spin`, spins) until `deadline`: real-time pacing.
    fn sleep_until(&self, deadline: Instant, spin: bool);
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
    /// The caller of a pulled role broke the protocol's order (a command before any state).
    #[error("out of order: {0}")]
    OutOfOrder(&'static str),
    /// A role asked for a port its component does not have in the run's topology.
    #[error("the topology gives the {} component no {what} {topic} of {frame} frames", .component.name())]
    NotInTopology { component: Component, what: &'static str, topic: String, frame: &'static str },
    #[error("{} died (its iceoryx2 node is dead)", process_names(.dead, *.sim))]
    PeerDied { dead: Vec<Component>, sim: Engine },
    #[error(
        "frame layout mismatch on {service}: this process speaks {ours}, the run's peers speak {theirs}: every process of a run must be built from the same frames (rebuild them together)"
    )]
    LayoutMismatch { service: String, ours: String, theirs: String },
}

impl inhand_protocol::Classify for TransportError {
    fn exit_kind(&self) -> inhand_protocol::ExitKind {
        use inhand_protocol::ExitKind;
        match self {
            TransportError::PeerDied { .. } => ExitKind::PeerDied,
            TransportError::LayoutMismatch { .. } => ExitKind::LayoutMismatch,
            TransportError::BadRunId(_) => ExitKind::BadInput,
            _ => ExitKind::Internal,
        }
    }
}

/// A frame with a header: what the runtime reads the run, sequence and phase from, and stamps.
pub trait Frame: Copy + core::fmt::Debug + 'static {
    fn header(&self) -> &FrameHeader;
    fn header_mut(&mut self) -> &mut FrameHeader;
}

macro_rules! frame_with_header {
    ($($t:ty),*) => {$(
        impl Frame for $t {
            fn header(&self) -> &FrameHeader {
                &self.header
            }
            fn header_mut(&mut self) -> &mut FrameHeader {
                &mut self.header
            }
        }
    )*};
}
frame_with_header!(SimState, JointCommand, GroundTruth, RejectionReport);

impl Frame for FrameHeader {
    fn header(&self) -> &FrameHeader {
        self
    }
    fn header_mut(&mut self) -> &mut FrameHeader {
        self
    }
}

/// How often a waiting component that hears nothing looks for dead peers.
pub const DEAD_PEER_CHECK: Duration = Duration::from_millis(200);

/// Calls `ready` after every wake-up until it yields a value; `None` once `timeout` has passed
/// without one (a peer is stuck). Every [`DEAD_PEER_CHECK`] of silence it looks for dead peers
/// and fails with [`TransportError::PeerDied`] if there are any, so that a killed peer is
/// noticed long before the timeout.
pub fn wait_until<T, E: From<TransportError>>(
    waiter: &(impl Waiter + ?Sized),
    timeout: Duration,
    mut ready: impl FnMut() -> Result<Option<T>, E>,
) -> Result<Option<T>, E> {
    let deadline = waiter.now() + timeout;
    let mut next_check = waiter.now() + DEAD_PEER_CHECK;
    loop {
        if let Some(value) = ready()? {
            return Ok(Some(value));
        }
        let now = waiter.now();
        if now >= next_check {
            waiter.check_peers()?;
            next_check = now + DEAD_PEER_CHECK;
        }
        let left = deadline.saturating_duration_since(now);
        if left.is_zero() {
            return Ok(None);
        }
        waiter.wait(left.min(next_check.saturating_duration_since(now)))?;
    }
}

/// The timeouts a component waits with.
#[derive(Debug, Clone, Copy)]
pub struct Patience {
    /// For the first input (it may take the whole start-up).
    pub startup: Duration,
    /// For every later one.
    pub peer: Duration,
}

/// Sends a component's rejection counts to the recorder (the stream's consumers).
pub fn send_rejections(
    reports: &dyn Publish<RejectionReport>,
    topic: &str,
    run_tag: u64,
    counts: &RejectCounts,
    stamp_ns: u64,
) -> Result<(), TransportError> {
    let header = FrameHeader { run_tag, phase: Phase::Done as u32, send_time_ns: stamp_ns, ..FrameHeader::ZERO };
    reports.publish(counts.to_report(header), &inhand_protocol::topology::stream(topic).woken_by(true))
}
