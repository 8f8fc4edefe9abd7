//! The component runtime: the loop every stage of the control path runs — wait for this
//! run's next input, validate it, compute, publish, wake the consumers, stop at the episode's
//! end, name a silent or dead peer, count what was rejected — written once.
//!
//! A [`Stage`] (the noise injector, the controller) is a small `impl` of what it computes; the
//! loop ([`drive`]) knows nothing of iceoryx2: it talks to [`Receive`], [`Publish`] and
//! [`Waiter`] ports. [`ipc`] gives it iceoryx2 ports (between processes or, with
//! `local::Service`, threads); [`memory`] gives it in-memory ports, so that what a stage
//! answers to a corrupt, repeated or foreign frame is unit-tested without iceoryx2.
//! The simulator (which owns the clock) and the recorder (which joins four streams) use the
//! same pieces: [`wait_until`], the [`Frame`] headers, the rejection report.

pub mod ipc;
pub mod memory;

pub use crate::ports::{Publish, Receive, TransportError, Waiter};
use crate::topology;
use inhand_frames::component::{Component, Engine};
use inhand_frames::validate::{RejectCounts, Rejection, Sequence};
use inhand_frames::{FrameHeader, GroundTruth, JointCommand, Phase, RejectionReport, SimState};
use std::time::Duration;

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
    waiter: &impl Waiter,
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

/// The time a stage is given with each input: the simulator owns time, so a stage reads it
/// from here, never from the wall clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Clock {
    /// The control cycle of the input.
    pub seq: u64,
    /// The simulated time of the input's state.
    pub sim_time_ns: u64,
}

/// What a stage sends in answer to one input; the runtime stamps and publishes it.
pub struct Outputs<T> {
    frames: Vec<(T, Option<&'static [Component]>)>,
}

impl<T> Outputs<T> {
    /// Sends `frame`, waking the consumers the topology names for it (the episode's last
    /// frame may wake more than the others).
    pub fn send(&mut self, frame: T) {
        self.frames.push((frame, None));
    }

    /// Sends `frame`, waking only those of the stream's consumers in `wake` (an injected
    /// fault's extra frame, which must not wake the recorder off its batch).
    pub fn send_waking(&mut self, frame: T, wake: &'static [Component]) {
        self.frames.push((frame, Some(wake)));
    }
}

/// One stage of the control path: it takes each input of its run in sequence and answers it.
pub trait Stage {
    type Input: Frame;
    type Output: Frame;
    /// This stage's place in the run.
    const COMPONENT: Component;
    /// The stream it reads; its producer is named when it falls silent.
    const INPUT: &'static str;
    /// The stream it writes; the topology says whom each frame wakes.
    const OUTPUT: &'static str;

    /// Answers one input of this run, newer than the last (the runtime has dropped other
    /// runs' frames and repeats). `Err` counts the input as rejected; what the stage put in
    /// `out` is sent either way (a held answer). The episode's last input (phase done) comes
    /// here too; after it the stage stops.
    fn process(&mut self, clock: Clock, input: &Self::Input, out: &mut Outputs<Self::Output>) -> Result<(), Rejection>;
}

/// Why a stage stopped before the episode's end.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StageError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error("no frame from {upstream} within {seconds} s: it stopped answering")]
    UpstreamSilent { upstream: &'static str, seconds: f64 },
}

/// What a stage did in one episode.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StageReport {
    /// Inputs answered (the last state included).
    pub processed: u64,
    pub rejected: RejectCounts,
}

/// The timeouts a stage waits with.
#[derive(Debug, Clone, Copy)]
pub struct Patience {
    /// For the first input (it may take the whole start-up).
    pub startup: Duration,
    /// For every later one.
    pub peer: Duration,
}

/// What a stage needs to know of its run: its frames' tag, its timeouts, and the engine
/// (to name the simulator's process).
#[derive(Debug, Clone, Copy)]
pub struct StageContext {
    pub run_tag: u64,
    pub patience: Patience,
    pub sim: Engine,
}

/// Runs `stage` over its ports until the episode's last input, or the error that stopped it.
/// The report is filled in either case.
pub fn drive<St: Stage>(
    stage: &mut St,
    input: &impl Receive<St::Input>,
    output: &impl Publish<St::Output>,
    waiter: &impl Waiter,
    context: StageContext,
    report: &mut StageReport,
) -> Result<(), StageError> {
    let StageContext { run_tag, patience, sim } = context;
    let upstream = topology::stream(St::INPUT).producer;
    let output_stream = topology::stream(St::OUTPUT);
    let (woken, woken_by_last) = (output_stream.woken_by(false), output_stream.woken_by(true));
    let mut sequence = Sequence::default();
    let mut out = Outputs { frames: Vec::new() };
    loop {
        let timeout = if report.processed == 0 { patience.startup } else { patience.peer };
        let done = wait_until(waiter, timeout, || -> Result<Option<bool>, StageError> {
            let mut done = None;
            while let Some(frame) = input.take()? {
                let received = waiter.stamp_ns();
                let header = *frame.header();
                if header.run_tag != run_tag {
                    report.rejected.add(Rejection::OtherRun);
                    continue;
                }
                match sequence.accept(header.seq) {
                    Ok(skipped) => report.rejected.gaps += skipped,
                    Err(rejection) => {
                        report.rejected.add(rejection);
                        continue;
                    }
                }
                let clock = Clock { seq: header.seq, sim_time_ns: header.sim_time_ns };
                if let Err(rejection) = stage.process(clock, &frame, &mut out) {
                    report.rejected.add(rejection);
                }
                for (mut frame, wake) in out.frames.drain(..) {
                    let last = frame.header().phase() == Some(Phase::Done);
                    let wake = wake.unwrap_or(if last { &woken_by_last } else { &woken });
                    frame.header_mut().recv_time_ns = received;
                    frame.header_mut().send_time_ns = waiter.stamp_ns();
                    output.publish(frame, wake)?;
                }
                report.processed += 1;
                // Nothing after the last state is read: the episode is over.
                if header.phase() == Some(Phase::Done) {
                    return Ok(Some(true));
                }
                done = Some(false);
            }
            Ok(done)
        })?;
        match done {
            Some(true) => return Ok(()),
            Some(false) => {}
            None => {
                return Err(StageError::UpstreamSilent {
                    upstream: upstream.process_name(sim),
                    seconds: timeout.as_secs_f64(),
                });
            }
        }
    }
}
