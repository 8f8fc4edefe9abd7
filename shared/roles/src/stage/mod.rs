//! The component runtime: the loop every stage of the control path runs — wait for this
//! run's next input, validate it, compute, publish, wake the consumers, stop at the episode's
//! end, name a silent or dead peer, count what was rejected — written once.
//!
//! A [`Stage`] (the noise injector, the controller) is a small `impl` of what it computes; the
//! loop ([`drive`]) knows nothing of iceoryx2: it talks to [`Receive`], [`Publish`] and
//! [`Waiter`] ports. [`ipc`] gives it iceoryx2 ports (between processes or, with
//! `local::Service`, threads); `crate::memory` gives it in-memory ports, so that what a stage
//! answers to a corrupt, repeated or foreign frame is unit-tested without iceoryx2.
//! The other two roles are `crate::source` (the simulator, which owns the clock) and
//! `crate::sink` (the recorder, which joins the streams by cycle).

pub mod ipc;
pub mod link;

use crate::peer::{PeerError, silent, waiting_for};
use inhand_frames::Phase;
use inhand_frames::component::{Component, Engine};
use inhand_frames::validate::{RejectCounts, Rejection, Sequence};
use inhand_protocol::topology;
pub use inhand_transport::ports::{
    DEAD_PEER_CHECK, Frame, Patience, Publish, Receive, TransportError, Waiter, wait_until,
};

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

/// What a stage did in one episode.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StageReport {
    /// Inputs answered (the last state included).
    pub processed: u64,
    pub rejected: RejectCounts,
}

/// What a stage needs to know of its run: its frames' tag, its timeouts, and the engine
/// (to name the simulator's process).
#[derive(Debug, Clone, Copy)]
pub struct StageContext {
    pub run_tag: u64,
    pub patience: Patience,
    pub sim: Engine,
}

/// The rules every stage applies to its input before it computes anything: frames of its
/// own run only, each cycle once and in order, skipped cycles counted as gaps.
#[derive(Debug, Clone, Default)]
pub struct InputGate {
    run_tag: u64,
    sequence: Sequence,
    /// The cycle whose input is awaited, for naming a silent or dead upstream.
    pub awaited: u64,
}

impl InputGate {
    pub fn new(run_tag: u64) -> Self {
        Self { run_tag, ..Self::default() }
    }

    /// Whether the frame with `header` is this run's next input; what it is not is counted.
    pub fn admit(&mut self, header: &inhand_frames::FrameHeader, rejected: &mut RejectCounts) -> bool {
        if header.run_tag != self.run_tag {
            rejected.add(Rejection::OtherRun);
            return false;
        }
        match self.sequence.accept(header.seq) {
            Ok(skipped) => {
                rejected.gaps += skipped;
                self.awaited = header.seq + 1;
                true
            }
            Err(rejection) => {
                rejected.add(rejection);
                false
            }
        }
    }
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
) -> Result<(), PeerError> {
    let StageContext { run_tag, patience, sim } = context;
    let upstream = topology::stream(St::INPUT).producer;
    let output_stream = topology::stream(St::OUTPUT);
    let (woken, woken_by_last) = (output_stream.woken_by(false), output_stream.woken_by(true));
    let mut gate = InputGate::new(run_tag);
    let mut out = Outputs { frames: Vec::new() };
    loop {
        let timeout = if report.processed == 0 { patience.startup } else { patience.peer };
        let done = wait_until(waiter, timeout, || -> Result<Option<bool>, TransportError> {
            let mut done = None;
            while let Some(frame) = input.take()? {
                let received = waiter.stamp_ns();
                let header = *frame.header();
                if !gate.admit(&header, &mut report.rejected) {
                    continue;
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
        })
        .map_err(waiting_for(St::INPUT, gate.awaited))?;
        match done {
            Some(true) => return Ok(()),
            Some(false) => {}
            None => return Err(silent(St::INPUT, gate.awaited, timeout, upstream.process_name(sim))),
        }
    }
}
