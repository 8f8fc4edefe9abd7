//! The simulator as a component of a run: publishes each state, waits for the command that
//! answers it (lockstep), steps. It owns time and the episode's phases.

use crate::episode::Simulation;
use crate::scene::SceneError;
use iceoryx2::prelude::Service;
use inhand_frames::validate::{RejectCounts, Rejection, check_command};
use inhand_frames::{FrameHeader, GroundTruth, JOINTS, JointCommand, Phase, RejectionReport, SimState};
use inhand_model::hand::HandModel;
use inhand_runtime::exit::{Classify, ExitKind};
use inhand_runtime::stage::ipc::send_rejections;
use inhand_runtime::stage::wait_until;
use inhand_runtime::transport::{
    Doorbell, Inbox, Outbox, RECORDER_BATCH, RECORDER_LAG, RunNode, TransportError, Wake, missing_components,
    monotonic_ns, process_names, topic,
};
use inhand_runtime::{Component, Engine, Run};
use std::time::Instant;

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimProcessError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error("{} not up after {seconds} s", process_names(.missing, *.sim))]
    StartupTimeout { missing: Vec<Component>, sim: Engine, seconds: f64 },
    #[error("no {what} for cycle {seq} within {seconds} s: {who} stopped answering")]
    PeerSilent { what: &'static str, seq: u64, seconds: f64, who: &'static str },
}

impl Classify for SimProcessError {
    fn exit_kind(&self) -> ExitKind {
        match self {
            SimProcessError::Transport(e) => e.exit_kind(),
            SimProcessError::Scene(_) => ExitKind::Internal,
            SimProcessError::StartupTimeout { .. } => ExitKind::PeersNotUp,
            SimProcessError::PeerSilent { .. } => ExitKind::PeerSilent,
        }
    }
}

/// Counters the simulator reports when the episode ends.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SimReport {
    pub cycles: u64,
}

/// Runs one episode, in lockstep or (`--realtime`) at wall-clock rate.
pub fn run<S: Service>(run: &Run) -> Result<SimReport, SimProcessError> {
    let mut filter = CommandFilter::new();
    let ports = Ports::<S>::open(run)?;
    inhand_runtime::placement::settle();
    if run.options.realtime { crate::realtime::run(ports, run, &mut filter) } else { lockstep(ports, run, &mut filter) }
}

/// What the simulator lets through to the joints: commands of this run, for the cycle at
/// hand, finite and within the joint limits. Others are counted and never applied.
pub(crate) struct CommandFilter {
    limits: [(f64, f64); JOINTS],
    pub counts: RejectCounts,
}

impl CommandFilter {
    fn new() -> Self {
        Self { limits: HandModel::shadow().joint_limits(), counts: RejectCounts::default() }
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
pub(crate) fn holding(header: FrameHeader, targets: [f64; JOINTS], state: &SimState) -> JointCommand {
    JointCommand {
        header,
        target_joint_angles_rad: targets,
        reference_pose_palm: state.object_pose_palm,
        planned_force_n: [0.0; 4],
    }
}

/// The simulator's ports and its episode, once every peer is up.
pub(crate) struct Ports<S: Service> {
    pub node: RunNode<S>,
    pub wake: Wake<S>,
    pub commands: Inbox<S, JointCommand>,
    pub acks: Inbox<S, FrameHeader>,
    pub truths: Outbox<S, GroundTruth>,
    pub states: Outbox<S, SimState>,
    /// The rejected commands' count, sent once before the last state.
    pub rejections: Outbox<S, RejectionReport>,
    /// Wakes the recorder once a cycle is complete (its command taken): it then reads the
    /// cycle's four frames at once, off the control path's hops.
    pub recorder: Doorbell<S>,
    pub sim: Simulation,
}

impl<S: Service> Ports<S> {
    fn open(run: &Run) -> Result<Self, SimProcessError> {
        let episode = &run.episode;
        let node = RunNode::<S>::for_run(run, Component::Simulator)?;
        let wake = node.wake(Component::Simulator)?;
        let commands = node.inbox::<JointCommand>(topic::COMMAND)?;
        let acks = node.inbox::<FrameHeader>(topic::RECORDER_ACK)?;
        let truths = node.outbox::<GroundTruth>(topic::GROUND_TRUTH, &[Component::Recorder])?;
        let rejections = node.outbox::<RejectionReport>(topic::SIMULATOR_REJECTIONS, &[Component::Recorder])?;
        let states = node.outbox::<SimState>(topic::SIM_STATE, &[Component::Noise, Component::Recorder])?;
        let sim = Simulation::for_episode(episode, node.run_tag)?;

        // Every peer rings once its ports exist; the timed wait only covers a ring sent before
        // this listener existed.
        let started = Instant::now();
        loop {
            let missing = missing_components(&node)?;
            if missing.is_empty() {
                break;
            }
            if started.elapsed() > run.startup_timeout() {
                let seconds = run.startup_timeout().as_secs_f64();
                return Err(SimProcessError::StartupTimeout { missing, sim: run.sim(), seconds });
            }
            wake.wait(std::time::Duration::from_millis(100))?;
        }
        let recorder = node.doorbell(Component::Recorder)?;
        Ok(Self { node, wake, commands, acks, truths, states, rejections, recorder, sim })
    }
}

/// Lockstep: publish state `k`, wait for the command answering it, step.
fn lockstep<S: Service>(ports: Ports<S>, run: &Run, filter: &mut CommandFilter) -> Result<SimReport, SimProcessError> {
    let Ports { node, wake, commands, acks, truths, states, rejections, recorder, mut sim } = ports;
    let mut report = SimReport::default();
    let mut acked: Option<u64> = None;
    let mut command_received_ns = 0;
    // The targets last applied: what a corrupt command is answered with.
    let mut applied = sim.observe().0.joint_angles_rad;
    loop {
        let (mut state, mut truth) = sim.observe();
        let done = state.header.phase() == Some(Phase::Done);
        if done {
            // Every command has been filtered: the counts are final.
            send_rejections(&rejections, node.run_tag, &filter.counts)?;
        }
        state.header.recv_time_ns = command_received_ns;
        truth.header.recv_time_ns = command_received_ns;
        truth.header.send_time_ns = monotonic_ns();
        // The recorder is woken once a batch's last command is in (below); only the last
        // state, which no command answers, wakes it itself.
        let last = if done { &[Component::Recorder][..] } else { &[] };
        truths.send_waking(truth, last)?;
        // Stamped last, so the hop to the noise injector counts only that frame's delivery.
        state.header.send_time_ns = monotonic_ns();
        states.send_waking(state, &[Component::Noise])?;
        let seq = state.header.seq;
        let silent =
            |what, who| SimProcessError::PeerSilent { what, seq, seconds: run.peer_timeout().as_secs_f64(), who };
        let recorder_name = Component::Recorder.process_name(run.sim());
        if done {
            wait_for_last_ack(&wake, &acks, node.run_tag, &mut acked, seq, run)
                .ok_or_else(|| silent("recorder acknowledgement", recorder_name))??;
            report.cycles = seq;
            return Ok(report);
        }
        let mut answer: Option<JointCommand> = None;
        let command = wait_until(&wake, run.peer_timeout(), || -> Result<Option<JointCommand>, TransportError> {
            while let Some(c) = commands.take()? {
                // Stamped as taken, as every stage stamps its input: the hop is the delivery.
                let received = monotonic_ns();
                // Another run's or another cycle's command is counted by the filter and dropped.
                if let Some(verdict) = filter.admit(&c, node.run_tag, Some(seq)) {
                    command_received_ns = received;
                    // A corrupt answer holds the joints where they were last sent.
                    answer = Some(if verdict.is_ok() { c } else { holding(c.header, applied, &state) });
                }
            }
            // Lockstep with the recorder too: it may trail by a batch or two, never more. Its
            // acknowledgements (one a batch) are read only when it might be too far behind.
            let recorder_close =
                |acked: Option<u64>| seq < RECORDER_LAG || acked.is_some_and(|a| a + RECORDER_LAG >= seq);
            if !recorder_close(acked) {
                drain_acks(&acks, node.run_tag, &mut acked)?;
            }
            Ok(answer.filter(|_| recorder_close(acked)))
        })?;
        // Without a command the controller (or the noise injector before it) stopped; with
        // one, the recorder fell behind.
        let command = command.ok_or_else(|| match answer {
            None => silent("command", Component::Controller.process_name(run.sim())),
            Some(_) => silent("recorder acknowledgement", recorder_name),
        })?;
        if seq % RECORDER_BATCH == RECORDER_BATCH - 1 {
            recorder.ring()?;
        }
        applied = command.target_joint_angles_rad;
        sim.advance(&command);
    }
}

/// Waits for the recorder's acknowledgement of the last cycle (the log is then complete):
/// `None` when it did not come within the peer timeout.
pub(crate) fn wait_for_last_ack<S: Service>(
    wake: &Wake<S>,
    acks: &Inbox<S, FrameHeader>,
    run_tag: u64,
    acked: &mut Option<u64>,
    seq: u64,
    run: &Run,
) -> Option<Result<(), TransportError>> {
    wait_until(wake, run.peer_timeout(), || -> Result<Option<()>, TransportError> {
        drain_acks(acks, run_tag, acked)?;
        Ok(acked.is_some_and(|a| a >= seq).then_some(()))
    })
    .transpose()
}

pub(crate) fn drain_acks<S: Service>(
    acks: &Inbox<S, FrameHeader>,
    run_tag: u64,
    acked: &mut Option<u64>,
) -> Result<(), TransportError> {
    while let Some(ack) = acks.take()? {
        if ack.run_tag == run_tag {
            *acked = Some(acked.map_or(ack.seq, |a| a.max(ack.seq)));
        }
    }
    Ok(())
}
