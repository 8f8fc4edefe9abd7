//! The source role: the component that owns the clock. It publishes each state and its ground
//! truth, takes the command that answers it through its filter, and steps — paced by the
//! controller's answers ([`lockstep`]) or by the wall clock ([`realtime`]), one loop each.
//! The simulator is a [`Source`] over its scene; the loops know nothing of physics or of
//! iceoryx2 ([`ipc`] gives them iceoryx2 ports, `crate::memory` in-memory ones).

pub mod ipc;
pub mod lockstep;
pub mod realtime;

use crate::peer::PeerError;
use inhand_frames::component::{Component, Engine};
use inhand_frames::validate::{RejectCounts, Rejection, check_command};
use inhand_frames::{FrameHeader, GroundTruth, JOINTS, JointCommand, Phase, RejectionReport, SimState};
use inhand_protocol::topology;
use inhand_transport::ports::{Publish, Receive, Ring, TransportError, Waiter, send_rejections};
use inhand_transport::transport::topic;
pub use inhand_transport::transport::{RECORDER_BATCH, RECORDER_LAG};
use std::time::Duration;

/// What a source steps: a simulation (or, one day, a real hand's driver).
pub trait Source {
    /// The state and the ground truth of the current step (the header carries its cycle,
    /// time and phase).
    fn observe(&self) -> (SimState, GroundTruth);
    /// Applies the command answering the current state and advances one step.
    fn advance(&mut self, command: &JointCommand);
    /// Why the source cannot go on, once it cannot (a Python engine that raised): the loop
    /// then ends with it. A Rust engine never fails.
    fn fault(&self) -> Option<String> {
        None
    }
}

/// The source's fault, if it has one, as the error that ends its loop.
fn fault_of(source: &dyn Source) -> Result<(), PeerError> {
    source.fault().map_or(Ok(()), |f| Err(PeerError::Source(f)))
}

/// What the source lets through to the joints: commands of this run, for the cycle at hand,
/// finite and within the joint limits. Others are counted and never applied.
pub struct CommandFilter {
    limits: [(f64, f64); JOINTS],
    pub counts: RejectCounts,
}

impl CommandFilter {
    pub fn new(limits: [(f64, f64); JOINTS]) -> Self {
        Self { limits, counts: RejectCounts::default() }
    }

    /// `Some(Ok)` for a command to apply at cycle `seq`, `Some(Err)` for a corrupt one answering
    /// it (the caller holds the last targets), `None` for one of another run or cycle.
    pub fn admit(&mut self, command: &JointCommand, run_tag: u64, seq: Option<u64>) -> Option<Result<(), Rejection>> {
        if command.header.run_tag != run_tag {
            self.counts.add(Rejection::OtherRun);
            return None;
        }
        if seq.is_some_and(|s| s != command.header.seq) {
            self.counts.add(Rejection::Repeat);
            return None;
        }
        Some(check_command(command, &self.limits).inspect_err(|r| self.counts.add(*r)))
    }
}

/// A command that holds `targets`, answering `header`.
pub fn holding(header: FrameHeader, targets: [f64; JOINTS], state: &SimState) -> JointCommand {
    JointCommand {
        header,
        target_joint_angles_rad: targets,
        reference_pose_palm: state.object_pose_palm,
        planned_force_n: [0.0; 4],
    }
}

/// The ports of a source, whatever carries the frames.
pub struct SourcePorts<'a> {
    pub commands: &'a dyn Receive<JointCommand>,
    pub acks: &'a dyn Receive<FrameHeader>,
    pub states: &'a dyn Publish<SimState>,
    pub truths: &'a dyn Publish<GroundTruth>,
    /// The rejected commands' count, sent once before the last state.
    pub rejections: &'a dyn Publish<RejectionReport>,
    /// Wakes the recorder once a batch of cycles is complete (lockstep) or every cycle (real time).
    pub recorder: &'a dyn Ring,
    pub waiter: &'a dyn Waiter,
}

/// Pacing: lockstep, or the wall clock (the run's context says which).
pub use crate::lifecycle::Pacing;

/// What a source needs to know of its run.
#[derive(Debug, Clone, Copy)]
pub struct SourceContext {
    pub run_tag: u64,
    pub peer_timeout: Duration,
    pub sim: Engine,
    pub pacing: Pacing,
}

/// What a source did in one episode.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SourceReport {
    /// Cycles stepped (the last state's sequence number).
    pub cycles: u64,
    pub rejected: RejectCounts,
}

/// Runs `source` over its ports until the recorder has acknowledged the episode's last state,
/// letting through only commands within `limits`. The report (with the filter's counts) is
/// filled in either case.
pub fn drive(
    source: &mut dyn Source,
    ports: &SourcePorts,
    context: SourceContext,
    limits: [(f64, f64); JOINTS],
    report: &mut SourceReport,
) -> Result<(), PeerError> {
    let mut episode = Episode { ports, context, wakes: StepWakes::from_topology(), filter: CommandFilter::new(limits) };
    let result = match context.pacing {
        Pacing::Lockstep => lockstep::run(source, &mut episode, report),
        Pacing::Realtime { period, spin } => realtime::run(source, &mut episode, report, period, spin),
    };
    report.rejected = episode.filter.counts;
    result
}

/// What both pacings' loops work with: the ports, the run, whom each step wakes, and the
/// command filter.
struct Episode<'a> {
    ports: &'a SourcePorts<'a>,
    context: SourceContext,
    wakes: StepWakes,
    filter: CommandFilter,
}

/// Whom a step's ground truth and state wake, by whether it is the episode's last: read from
/// the topology once, not every cycle.
struct StepWakes {
    truth: [Vec<Component>; 2],
    state: [Vec<Component>; 2],
}

impl StepWakes {
    fn from_topology() -> Self {
        let (truth, state) = (topology::stream(topic::GROUND_TRUTH), topology::stream(topic::SIM_STATE));
        Self {
            truth: [false, true].map(|last| truth.woken_by(last)),
            state: [false, true].map(|last| state.woken_by(last)),
        }
    }
}

/// The state and ground truth of the current step, published: the truth first, the state
/// last (stamped last, so that the hop to the noise injector counts only its delivery). At the
/// last state the rejection counts go first: every command has been filtered.
fn publish_step(
    ports: &SourcePorts,
    context: &SourceContext,
    wakes: &StepWakes,
    filter: &CommandFilter,
    mut state: SimState,
    mut truth: GroundTruth,
) -> Result<bool, TransportError> {
    let done = state.header.phase() == Some(Phase::Done);
    if done {
        send_rejections(
            ports.rejections,
            topic::SIMULATOR_REJECTIONS,
            context.run_tag,
            &filter.counts,
            ports.waiter.stamp_ns(),
        )?;
    }
    truth.header.send_time_ns = ports.waiter.stamp_ns();
    // The recorder is woken once a batch's last command is in; only the last state, which no
    // command answers, wakes it itself (as the topology has it).
    ports.truths.publish(truth, &wakes.truth[usize::from(done)])?;
    state.header.send_time_ns = ports.waiter.stamp_ns();
    ports.states.publish(state, &wakes.state[usize::from(done)])?;
    Ok(done)
}

/// Waits for the recorder's acknowledgement of the last cycle (the log is then complete).
fn wait_for_last_ack(
    ports: &SourcePorts,
    context: &SourceContext,
    acked: &mut Option<u64>,
    seq: u64,
) -> Result<(), PeerError> {
    let what = "recorder acknowledgement";
    let who = Component::Recorder.process_name(context.sim);
    inhand_transport::ports::wait_until(ports.waiter, context.peer_timeout, || -> Result<Option<()>, TransportError> {
        drain_acks(ports.acks, context.run_tag, acked)?;
        Ok(acked.is_some_and(|a| a >= seq).then_some(()))
    })
    .map_err(crate::peer::waiting_for(what, seq))?
    .ok_or_else(|| crate::peer::silent(what, seq, context.peer_timeout, who))
}

/// Takes the recorder's acknowledgements of this run: the newest cycle it has written.
fn drain_acks(acks: &dyn Receive<FrameHeader>, run_tag: u64, acked: &mut Option<u64>) -> Result<(), TransportError> {
    while let Some(ack) = acks.take()? {
        if ack.run_tag == run_tag {
            *acked = Some(acked.map_or(ack.seq, |a| a.max(ack.seq)));
        }
    }
    Ok(())
}
