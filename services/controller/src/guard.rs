//! The command guard: a wrapper around the controller (not inside its maths) that keeps every
//! joint target within its limits and within `max_target_step_rad` of the last command, and
//! that answers a rejected input by holding the last targets.

use crate::Controller;
use inhand_frames::validate::{Rejection, check_state};
use inhand_frames::{
    COMMAND_FLAG_CLAMPED, COMMAND_FLAG_HELD, FINGERS, FrameHeader, JOINTS, JointCommand, Phase, Pose, SimState,
};
use inhand_model::config::InhandConfig;
use inhand_model::hand::HandModel;
use inhand_model::task::Task;

#[derive(Debug, Clone)]
pub struct GuardedController {
    controller: Controller,
    limits: [(f64, f64); JOINTS],
    max_step_rad: f64,
    last: Option<JointCommand>,
}

impl GuardedController {
    pub fn new(controller: Controller, hand: &HandModel, max_step_rad: f64) -> Self {
        Self { controller, limits: hand.joint_limits(), max_step_rad, last: None }
    }

    /// inhand's controller for an episode's configuration and task, guarded: what the
    /// controller process runs, and what its Python module runs.
    pub fn for_episode(config: &InhandConfig, task: Task) -> Self {
        let hand = HandModel::shadow();
        let controller = Controller::new(hand.clone(), config.controller.clone(), config.timing.clone(), task);
        Self::new(controller, &hand, config.controller.max_target_step_rad)
    }

    /// The command answering a sensed state (none for the last one) and the state's check: a
    /// corrupt state is never acted on, it is answered by holding.
    pub fn answer(&mut self, state: &SimState) -> Option<(JointCommand, Result<(), Rejection>)> {
        if state.header.phase() == Some(Phase::Done) {
            return None;
        }
        let checked = check_state(state);
        let command = match checked {
            Ok(()) => self.step(state),
            Err(_) => self.hold(state),
        };
        Some((command, checked))
    }

    /// The controller inside the guard.
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// The controller's answer to a checked state, clamped; flagged when clamping changed it.
    pub fn step(&mut self, state: &SimState) -> JointCommand {
        let mut command = self.controller.step(state);
        let previous = self.last.map(|c| c.target_joint_angles_rad);
        let mut clamped = false;
        for k in 0..JOINTS {
            let (lo, hi) = self.limits[k];
            let mut target = command.target_joint_angles_rad[k].clamp(lo, hi);
            if let Some(previous) = previous {
                target = target.clamp(previous[k] - self.max_step_rad, previous[k] + self.max_step_rad);
            }
            clamped |= target != command.target_joint_angles_rad[k];
            command.target_joint_angles_rad[k] = target;
        }
        if clamped {
            command.header.flags |= COMMAND_FLAG_CLAMPED;
        }
        self.last = Some(command);
        command
    }

    /// Holds the joints for a state that was rejected: the last command again; before the
    /// first command, the measured angles where they are finite (clamped into the limits),
    /// else the limit nearest zero. Flagged as held.
    pub fn hold(&self, state: &SimState) -> JointCommand {
        let header = FrameHeader { flags: COMMAND_FLAG_HELD, send_time_ns: 0, recv_time_ns: 0, ..state.header };
        match self.last {
            Some(last) => JointCommand { header, ..last },
            None => {
                let targets = first_hold(state, &self.limits);
                let pose = state.object_pose_palm;
                let finite = pose.position_m.iter().chain(&pose.orientation_xyzw).all(|v| v.is_finite());
                JointCommand {
                    header,
                    target_joint_angles_rad: targets,
                    reference_pose_palm: if finite { pose } else { Pose::IDENTITY },
                    planned_force_n: [0.0; FINGERS],
                }
            }
        }
    }
}

/// The targets that hold the joints before any command: the measured angles where they are
/// finite, else zero, each clamped into its limits.
pub fn first_hold(state: &SimState, limits: &[(f64, f64); JOINTS]) -> [f64; JOINTS] {
    std::array::from_fn(|k| {
        let (lo, hi) = limits[k];
        let measured = state.joint_angles_rad[k];
        if measured.is_finite() { measured } else { 0.0 }.clamp(lo, hi)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use inhand_frames::{FingertipContact, Phase};
    use inhand_model::config::InhandConfig;
    use inhand_model::task::Task;

    fn guarded(max_step_rad: f64) -> GuardedController {
        let config = InhandConfig::default();
        let hand = HandModel::shadow();
        let controller = Controller::new(hand.clone(), config.controller, config.timing, Task::TranslateY);
        GuardedController::new(controller, &hand, max_step_rad)
    }

    fn state(q: [f64; JOINTS], seq: u64) -> SimState {
        SimState {
            header: FrameHeader { seq, phase: Phase::Grasp as u32, ..FrameHeader::ZERO },
            joint_angles_rad: q,
            fingertips: [FingertipContact::NONE; 4],
            object_pose_palm: Pose::IDENTITY,
            tactile_time_ns: 0,
            pose_time_ns: 0,
        }
    }

    #[test]
    fn a_sound_state_is_stepped_a_corrupt_one_held_and_the_last_one_not_answered() {
        let mut guard = GuardedController::for_episode(&InhandConfig::default(), Task::TranslateY);
        let (first, checked) = guard.answer(&state([0.3; JOINTS], 0)).expect("answered");
        assert!(checked.is_ok() && first.header.flags & COMMAND_FLAG_HELD == 0);
        let mut corrupt = state([0.3; JOINTS], 1);
        corrupt.fingertips[2].force_n = f64::NAN;
        let (held, checked) = guard.answer(&corrupt).expect("answered");
        assert!(checked.is_err() && held.header.flags & COMMAND_FLAG_HELD != 0);
        assert_eq!(held.target_joint_angles_rad, first.target_joint_angles_rad);
        let mut last = state([0.3; JOINTS], 2);
        last.header.phase = Phase::Done as u32;
        assert!(guard.answer(&last).is_none());
    }

    #[test]
    fn targets_stay_within_limits_and_the_step_bound() {
        let mut guard = guarded(0.001);
        let limits = HandModel::shadow().joint_limits();
        let first = guard.step(&state([0.3; JOINTS], 0));
        // A measured posture far away: the controller's targets would jump; the guard allows 1 mrad.
        let second = guard.step(&state([1.2; JOINTS], 1));
        for k in 0..JOINTS {
            let (lo, hi) = limits[k];
            assert!((lo..=hi).contains(&first.target_joint_angles_rad[k]), "joint {k}");
            assert!((second.target_joint_angles_rad[k] - first.target_joint_angles_rad[k]).abs() <= 0.001 + 1e-12);
        }
        assert_ne!(second.header.flags & COMMAND_FLAG_CLAMPED, 0);
    }

    #[test]
    fn a_held_command_repeats_the_last_targets_for_the_rejected_state() {
        let mut guard = guarded(0.02);
        let last = guard.step(&state([0.3; JOINTS], 4));
        let held = guard.hold(&state([0.5; JOINTS], 5));
        assert_eq!(held.target_joint_angles_rad, last.target_joint_angles_rad);
        assert_eq!(held.header.seq, 5);
        assert_eq!(held.header.flags, COMMAND_FLAG_HELD);
    }
}
