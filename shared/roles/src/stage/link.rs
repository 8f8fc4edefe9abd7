//! The controller's stage, pulled instead of driven: for a controller whose loop is not the
//! runtime's — a Python class's process, the Gymnasium environment (through the Python
//! module) — the same rules as [`super::drive`]: this run's frames only, each cycle once and
//! in order, the frame checks, a silent or dead upstream named, the rejection counts to the
//! recorder after the last state.
//!
//! The caller takes a state ([`ControllerLink::next_state`]), computes, and answers it
//! ([`ControllerLink::answer`]); at the last state (phase done) it calls
//! [`ControllerLink::finish`].

use super::{InputGate, Patience, TransportError, wait_until};
use crate::peer::{PeerError, announce, silent, waiting_for};
use iceoryx2::prelude::Service;
use inhand_frames::component::{Component, Engine};
use inhand_frames::validate::{RejectCounts, Rejection, check_state};
use inhand_frames::{GroundTruth, JointCommand, Phase, RejectionReport, SimState};
use inhand_protocol::topology::{self, topic};
use inhand_transport::port_set::PortSet;
use inhand_transport::ports::{Publish, Waiter, send_rejections};
use inhand_transport::transport::{Inbox, Outbox, RunNode, Wake};
use std::time::{Duration, Instant};

/// A sensed state taken in, with what the frame checks found.
#[derive(Debug, Clone, Copy)]
pub struct Taken {
    pub state: SimState,
    /// CLOCK_MONOTONIC when it was taken (the command's receive stamp).
    pub received_ns: u64,
    /// Why it may not be acted on (counted already), if it may not.
    pub problem: Option<Rejection>,
    /// The ground truth of the same cycle, when the link reads the truth and it came.
    pub truth: Option<GroundTruth>,
}

/// The controller's node and ports in one run.
pub struct ControllerLink<S: Service> {
    // Ports before the node: they are dropped first. Taken out of the topology's set once, so
    // that each cycle reads and writes them without a lookup.
    wake: Wake<S>,
    sensed: Inbox<S, SimState>,
    commands: Outbox<S, JointCommand>,
    rejections: Outbox<S, RejectionReport>,
    /// The ground truth, for the Gymnasium environment's `info`: off the topology, which gives
    /// a controller no truth.
    truths: Option<Inbox<S, GroundTruth>>,
    node: RunNode<S>,
    gate: InputGate,
    patience: Patience,
    sim: Engine,
    rejected: RejectCounts,
    processed: u64,
    /// When the wait for the awaited state began (a wait may be resumed: [`Self::next_state`]).
    waiting_since: Option<Instant>,
    command_wakes: Vec<Component>,
    last: Option<Taken>,
}

impl<S: Service> ControllerLink<S> {
    /// Joins run `run_id` (on engine `sim`, which names the simulator's process in errors) as
    /// its controller: its ports as the topology gives them (inputs before outputs), then the
    /// hello. With `with_truth` it reads the ground truth too: the Gymnasium environment's
    /// `info`, never a controller's.
    pub fn open(run_id: &str, sim: Engine, patience: Patience, with_truth: bool) -> Result<Self, PeerError> {
        let node = RunNode::<S>::in_run(run_id, Component::Controller, sim, false)?;
        let truths = with_truth.then(|| node.inbox::<GroundTruth>(topic::GROUND_TRUTH)).transpose()?;
        let mut ports = PortSet::open(&node, Component::Controller)?;
        let sensed = ports.take_inbox::<SimState>(topic::SENSED_STATE)?;
        let commands = ports.take_outbox::<JointCommand>(topic::COMMAND)?;
        let rejections = ports.take_outbox::<RejectionReport>(topic::CONTROLLER_REJECTIONS)?;
        announce(&node)?;
        Ok(Self {
            gate: InputGate::new(node.run_tag),
            wake: ports.wake,
            sensed,
            commands,
            rejections,
            truths,
            node,
            patience,
            sim,
            rejected: RejectCounts::default(),
            processed: 0,
            waiting_since: None,
            command_wakes: topology::stream(topic::COMMAND).woken_by(false),
            last: None,
        })
    }

    /// Waits for this run's next sensed state, for at most `slice` (`None`: until the
    /// timeout). `Ok(None)` when the slice passed first: call again to go on waiting (the
    /// caller may look at its own processes in between); the timeout counts from the first
    /// call. A state that fails the frame checks is counted and returned with its problem
    /// (all but the last, which nothing answers).
    pub fn next_state(&mut self, slice: Option<Duration>) -> Result<Option<Taken>, PeerError> {
        let timeout = if self.processed == 0 { self.patience.startup } else { self.patience.peer };
        let since = *self.waiting_since.get_or_insert_with(Instant::now);
        let left = timeout.saturating_sub(since.elapsed());
        let (sensed, truths, gate, rejected, wake) =
            (&self.sensed, &self.truths, &mut self.gate, &mut self.rejected, &self.wake);
        let found = wait_until(wake, slice.map_or(left, |s| s.min(left)), || -> Result<_, TransportError> {
            while let Some(state) = sensed.take()? {
                let received_ns = wake.stamp_ns();
                if gate.admit(&state.header, rejected) {
                    return Ok(Some((state, received_ns)));
                }
            }
            Ok(None)
        })
        .map_err(waiting_for(topic::SENSED_STATE, self.gate.awaited))?;
        let Some((state, received_ns)) = found else {
            if since.elapsed() < timeout {
                return Ok(None);
            }
            let upstream = topology::stream(topic::SENSED_STATE).producer;
            return Err(silent(topic::SENSED_STATE, self.gate.awaited, timeout, upstream.process_name(self.sim)));
        };
        self.waiting_since = None;
        self.processed += 1;
        // The last state is answered by no command: nothing acts on it, nothing is checked
        // (as inhand's controller has it).
        let last = state.header.phase() == Some(Phase::Done);
        let problem = if last { None } else { check_state(&state).err() };
        if let Some(rejection) = problem {
            self.rejected.add(rejection);
        }
        // The truth of a cycle is published before its state: it is in when the state is.
        let mut truth = None;
        if let Some(truths) = truths {
            while let Some(frame) = truths.take()? {
                if frame.header.run_tag == self.node.run_tag && frame.header.seq == state.header.seq {
                    truth = Some(frame);
                }
            }
        }
        let taken = Taken { state, received_ns, problem, truth };
        self.last = Some(taken);
        Ok(Some(taken))
    }

    /// Answers the last state taken with `command` (its targets, flags, reference and
    /// planned forces; the header's cycle, time, run and stamps are set here).
    pub fn answer(&mut self, mut command: JointCommand) -> Result<(), PeerError> {
        let Some(taken) = &self.last else {
            return Err(TransportError::OutOfOrder("a command before any state").into());
        };
        let source = taken.state.header;
        let header = &mut command.header;
        (header.seq, header.sim_time_ns, header.run_tag, header.phase) =
            (source.seq, source.sim_time_ns, source.run_tag, source.phase);
        header.recv_time_ns = taken.received_ns;
        header.send_time_ns = self.wake.stamp_ns();
        self.commands.publish(command, &self.command_wakes)?;
        Ok(())
    }

    /// At the last state: the rejection counts, to the recorder.
    pub fn finish(&self) -> Result<(), PeerError> {
        let last = self.last.as_ref().map(|t| t.state.header.phase());
        if last != Some(Some(Phase::Done)) {
            return Err(TransportError::OutOfOrder("the rejection counts before the last state").into());
        }
        send_rejections(
            &self.rejections,
            topic::CONTROLLER_REJECTIONS,
            self.node.run_tag,
            &self.rejected,
            self.wake.stamp_ns(),
        )?;
        Ok(())
    }

    /// What was rejected so far.
    pub fn rejected(&self) -> RejectCounts {
        self.rejected
    }

    /// States taken so far (the last included).
    pub fn processed(&self) -> u64 {
        self.processed
    }

    /// This run's frames' tag.
    pub fn run_tag(&self) -> u64 {
        self.node.run_tag
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::prelude::local;
    use inhand_frames::{FingertipContact, FrameHeader, JOINTS, Pose};
    use inhand_protocol::run_tag;

    fn state(seq: u64, tag: u64, phase: Phase) -> SimState {
        let tip = FingertipContact { location_palm_m: [0.01, -0.05, 0.11], force_n: 0.5, in_contact: 1, _reserved: 0 };
        SimState {
            header: FrameHeader {
                seq,
                run_tag: tag,
                phase: phase as u32,
                sim_time_ns: seq * 1_000_000,
                ..FrameHeader::ZERO
            },
            joint_angles_rad: [0.1; JOINTS],
            fingertips: [tip; 4],
            object_pose_palm: Pose::IDENTITY,
            tactile_time_ns: 0,
            pose_time_ns: 0,
        }
    }

    #[test]
    fn the_link_keeps_the_stages_rules_and_answers_in_order() {
        let run = "link-test-1";
        let tag = run_tag(run);
        let patience = Patience { startup: Duration::from_millis(300), peer: Duration::from_millis(300) };
        // The simulator's ports first: the link's hello rings it.
        let sim = RunNode::<local::Service>::new(run, Component::Simulator).unwrap();
        let _sim_wake = sim.wake(Component::Simulator).unwrap();
        let commands = sim.inbox::<JointCommand>(topic::COMMAND).unwrap();
        let recorder = RunNode::<local::Service>::new(run, Component::Recorder).unwrap();
        let _recorder_wake = recorder.wake(Component::Recorder).unwrap();
        let reports = recorder.inbox::<RejectionReport>(topic::CONTROLLER_REJECTIONS).unwrap();
        let mut link = ControllerLink::<local::Service>::open(run, Engine::Rapier, patience, false).unwrap();
        let noise = RunNode::<local::Service>::new(run, Component::Noise).unwrap();
        let sensed = noise.outbox::<SimState>(topic::SENSED_STATE, &[Component::Controller]).unwrap();

        assert!(link.answer(command()).is_err(), "no command before a state");
        let mut corrupt = state(3, tag, Phase::Grasp);
        corrupt.joint_angles_rad[4] = f64::NAN;
        for frame in [
            state(0, tag, Phase::Grasp),
            state(1, tag ^ 1, Phase::Grasp),
            state(0, tag, Phase::Grasp),
            corrupt,
            state(4, tag, Phase::Done),
        ] {
            sensed.send(frame).unwrap();
        }
        let first = link.next_state(None).unwrap().expect("a state");
        assert_eq!((first.state.header.seq, first.problem), (0, None));
        link.answer(command()).unwrap();
        let sent = commands.take().unwrap().expect("the command");
        assert_eq!((sent.header.seq, sent.header.run_tag, sent.header.sim_time_ns), (0, tag, 0));
        assert_eq!(sent.header.recv_time_ns, first.received_ns);
        assert!(sent.header.send_time_ns >= first.received_ns);

        let second = link.next_state(None).unwrap().expect("a state");
        assert_eq!(second.state.header.seq, 3, "another run's state and the repeat are dropped");
        assert_eq!(second.problem, Some(Rejection::NonFinite("joint_angles_rad")));
        let counts = link.rejected();
        assert_eq!((counts.other_run, counts.repeats, counts.non_finite, counts.gaps), (1, 1, 1, 2));
        assert!(link.finish().is_err(), "the counts go after the last state only");

        let last = link.next_state(None).unwrap().expect("the last state");
        assert_eq!((last.state.header.phase(), last.problem), (Some(Phase::Done), None));
        link.finish().unwrap();
        let report = reports.take().unwrap().expect("the rejection counts");
        assert_eq!((report.header.run_tag, report.other_run, report.non_finite, report.gaps), (tag, 1, 1, 2));

        // Nothing more comes: a slice ends the wait early; the timeout names the noise injector.
        assert!(link.next_state(Some(Duration::from_millis(20))).unwrap().is_none());
        let silent = link.next_state(None).unwrap_err().to_string();
        assert!(silent.contains("no sensed_state for cycle 5") && silent.contains("inhand-noise"), "{silent}");
    }

    fn command() -> JointCommand {
        JointCommand {
            header: FrameHeader::ZERO,
            target_joint_angles_rad: [0.1; JOINTS],
            reference_pose_palm: Pose::IDENTITY,
            planned_force_n: [0.5; 4],
        }
    }
}
