//! The controller as a stage of the control path: answers every sensed state of its run with
//! a command. A corrupt state is never acted on: the guard holds the last targets for its cycle.
//! In an open-loop replay the stage plays a log's commands instead of computing them.

use crate::player::CommandPlayer;
use inhand_controller::GuardedController;
use inhand_frames::validate::Rejection;
use inhand_frames::{JointCommand, Phase, SimState};
use inhand_model::config::InhandConfig;
use inhand_model::task::Task;
use inhand_runtime::run::FaultPlan;
use inhand_runtime::stage::{Clock, Outputs, Stage};
use inhand_runtime::transport::topic;
use inhand_runtime::{Component, Fault, Run};

pub struct ControllerStage {
    source: Source,
    faults: FaultPlan,
}

/// Where the stage's commands come from.
enum Source {
    Controller(Box<GuardedController>),
    Recorded(CommandPlayer),
}

impl ControllerStage {
    pub fn new(run: &Run) -> Self {
        Self::for_episode(&run.episode.config, run.episode.task, run.faults())
    }

    /// The stage of an episode's configuration and task (a replay builds it from a log).
    pub fn for_episode(config: &InhandConfig, task: Task, faults: FaultPlan) -> Self {
        let guarded = GuardedController::for_episode(config, task);
        Self { source: Source::Controller(Box::new(guarded)), faults }
    }

    /// The stage that plays a recorded episode's commands (they carry its injected faults).
    pub fn playing(player: CommandPlayer) -> Self {
        Self { source: Source::Recorded(player), faults: FaultPlan { fault: Fault::None, every: 1 } }
    }

    /// The controller's force integrals (none when playing a log's commands).
    pub fn force_integrals_n_s(&self) -> Option<[f64; inhand_frames::FINGERS]> {
        match &self.source {
            Source::Controller(controller) => Some(controller.controller().force_integrals_n_s()),
            Source::Recorded(_) => None,
        }
    }

    /// The command answering a state (none for the last one) and the state's check: a
    /// corrupt state is answered by holding.
    pub fn answer(&mut self, state: &SimState) -> Option<(JointCommand, Result<(), Rejection>)> {
        let (mut command, checked) = match &mut self.source {
            Source::Controller(controller) => controller.answer(state)?,
            Source::Recorded(_) if state.header.phase() == Some(Phase::Done) => return None,
            Source::Recorded(player) => return Some((player.answer(state), Ok(()))),
        };
        self.inject_fault(&mut command);
        Some((command, checked))
    }

    /// `--inject-fault nan-command | out-of-range-command`: a rogue controller, past the guard.
    fn inject_fault(&self, command: &mut JointCommand) {
        let seq = command.header.seq;
        if self.faults.at(Fault::NanCommand, seq) {
            command.target_joint_angles_rad[7] = f64::NAN;
        }
        if self.faults.at(Fault::OutOfRangeCommand, seq) {
            command.target_joint_angles_rad[7] = 3.0;
        }
    }
}

impl Stage for ControllerStage {
    type Input = SimState;
    type Output = JointCommand;
    const COMPONENT: Component = Component::Controller;
    const INPUT: &'static str = topic::SENSED_STATE;
    const OUTPUT: &'static str = topic::COMMAND;

    fn process(&mut self, _clock: Clock, state: &SimState, out: &mut Outputs<JointCommand>) -> Result<(), Rejection> {
        let Some((command, checked)) = self.answer(state) else { return Ok(()) };
        // The simulator wakes the recorder when it takes the command.
        out.send(command);
        checked
    }
}

#[cfg(test)]
mod tests {
    //! What the controller answers, driven by the runtime's loop in memory: a command for every
    //! state of its run, a held one for a corrupt state (the very first included), nothing for
    //! another run's, a repeated or the last state; and the name of a silent noise injector.
    use super::*;
    use inhand_frames::validate::RejectCounts;
    use inhand_frames::{COMMAND_FLAG_HELD, FingertipContact, FrameHeader, Pose};
    use inhand_model::hand::HandModel;
    use inhand_runtime::memory::run_in_memory;
    use inhand_runtime::peer::PeerError;
    use inhand_runtime::run::run_tag;
    use inhand_runtime::{EpisodeArgs, RunOptions};

    const RUN: &str = "unit";

    fn stage() -> ControllerStage {
        let run = RunOptions::lockstep(EpisodeArgs::default(), RUN, "unused").resolve().expect("valid");
        ControllerStage::new(&run)
    }

    fn state(seq: u64, phase: Phase) -> SimState {
        let tip = FingertipContact { location_palm_m: [0.01, -0.05, 0.11], force_n: 0.5, in_contact: 1, _reserved: 0 };
        let header = FrameHeader { seq, run_tag: run_tag(RUN), phase: phase as u32, ..FrameHeader::ZERO };
        SimState {
            header,
            joint_angles_rad: HandModel::shadow().joint_limits().map(|(lo, hi)| (lo + hi) / 2.0),
            fingertips: [tip; 4],
            object_pose_palm: Pose { position_m: [0.011, -0.05, 0.115], ..Pose::IDENTITY },
            tactile_time_ns: 0,
            pose_time_ns: 0,
        }
    }

    #[test]
    fn every_state_is_answered_once_and_the_last_ends_the_episode() {
        let states = [state(0, Phase::Grasp), state(1, Phase::Grasp), state(2, Phase::Done), state(3, Phase::Grasp)];
        let run = run_in_memory(&mut stage(), states, run_tag(RUN), &[]);
        assert!(run.result.is_ok(), "{:?}", run.result);
        let seqs: Vec<u64> = run.frames().iter().map(|c| c.header.seq).collect();
        assert_eq!(seqs, [0, 1], "no command answers the last state, nothing after it is read");
        assert!(run.sent.iter().all(|(_, wake)| wake == &[Component::Simulator]));
        assert_eq!(run.report.rejected, RejectCounts::default());
    }

    #[test]
    fn a_corrupt_first_state_is_answered_by_holding_the_measured_angles() {
        let mut corrupt = state(0, Phase::Grasp);
        corrupt.fingertips[1].force_n = f64::NAN;
        corrupt.joint_angles_rad[4] = f64::INFINITY;
        let run = run_in_memory(&mut stage(), [corrupt, state(1, Phase::Done)], run_tag(RUN), &[]);
        let held = run.frames()[0];
        assert_eq!(held.header.seq, 0);
        assert_ne!(held.header.flags & COMMAND_FLAG_HELD, 0);
        let limits = HandModel::shadow().joint_limits();
        for (k, target) in held.target_joint_angles_rad.iter().enumerate() {
            assert!(target.is_finite() && *target >= limits[k].0 && *target <= limits[k].1, "joint {k}: {target}");
        }
        assert_eq!(held.target_joint_angles_rad[0], corrupt.joint_angles_rad[0], "a measured angle is held");
        assert_eq!(run.report.rejected.non_finite, 1);
    }

    #[test]
    fn a_corrupt_later_state_holds_the_last_command() {
        let mut corrupt = state(1, Phase::Grasp);
        corrupt.object_pose_palm.orientation_xyzw = [0.0, 0.0, 0.0, 3.0];
        let run =
            run_in_memory(&mut stage(), [state(0, Phase::Grasp), corrupt, state(2, Phase::Done)], run_tag(RUN), &[]);
        let commands = run.frames();
        assert_eq!(commands.len(), 2);
        assert_eq!(commands[1].target_joint_angles_rad, commands[0].target_joint_angles_rad);
        assert_ne!(commands[1].header.flags & COMMAND_FLAG_HELD, 0);
        assert_eq!(run.report.rejected.out_of_range, 1);
    }

    #[test]
    fn foreign_and_repeated_states_are_counted_and_never_answered() {
        let mut foreign = state(1, Phase::Grasp);
        foreign.header.run_tag = run_tag("another");
        let states =
            [state(0, Phase::Grasp), foreign, state(0, Phase::Grasp), state(3, Phase::Grasp), state(4, Phase::Done)];
        let run = run_in_memory(&mut stage(), states, run_tag(RUN), &[]);
        let seqs: Vec<u64> = run.frames().iter().map(|c| c.header.seq).collect();
        assert_eq!(seqs, [0, 3]);
        let counts = run.report.rejected;
        assert_eq!((counts.other_run, counts.repeats, counts.gaps), (1, 1, 2));
    }

    #[test]
    fn a_silent_noise_injector_is_named_after_the_peer_timeout() {
        let run = run_in_memory(&mut stage(), [state(0, Phase::Grasp)], run_tag(RUN), &[]);
        let Err(PeerError::Silent { what, seq, seconds, who }) = &run.result else { panic!("{:?}", run.result) };
        assert_eq!((what.as_str(), *seq, *seconds, who.as_str()), ("sensed_state", 1, 2.0, "inhand-noise"));
        assert_eq!(run.frames().len(), 1);
    }

    #[test]
    fn a_dead_peer_is_named_within_the_dead_peer_check() {
        let run = run_in_memory(&mut stage(), [state(0, Phase::Grasp)], run_tag(RUN), &[Component::Simulator]);
        let error = run.result.expect_err("a dead peer ends the stage").to_string();
        assert_eq!(
            error,
            "inhand-sim-rapier died (its iceoryx2 node is dead) with sensed_state of cycle 1 still to come"
        );
        assert!(run.waited <= inhand_runtime::stage::DEAD_PEER_CHECK);
    }

    #[test]
    fn injected_command_faults_come_after_the_guard() {
        let mut stage = stage();
        stage.faults.fault = Fault::NanCommand;
        let run = run_in_memory(&mut stage, [state(0, Phase::Grasp), state(1, Phase::Done)], run_tag(RUN), &[]);
        assert!(run.frames()[0].target_joint_angles_rad[7].is_nan(), "cycle 0 is injected too");
    }
}
