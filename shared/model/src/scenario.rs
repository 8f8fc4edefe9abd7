//! What any simulator of an inhand episode sets up, whichever physics engine runs it: the
//! hand's starting posture (the pre-grasp, from the hand's IK), where the object stands, the
//! servo and friction settings, and the phases' step boundaries. Scenario knowledge: only
//! simulators read it. `inhand scene --json` prints it for the PyBullet bridge, so that both
//! engines start every episode from the same numbers.

use crate::episode::Episode;
use crate::gravity::Gravity;
use crate::hand::{HAND_URDF, HandModel, JOINT_NAMES, Unreachable, finger_spread_m, object_placement_m, palm_in_world};
use crate::object::ObjectSpec;
use inhand_frames::{JOINTS, Phase, Pose};
use serde::Serialize;

/// Fingertip clearance of the pre-grasp posture.
pub const PREGRASP_CLEARANCE_M: f64 = 0.008;

/// Joint servos: a spring-damper towards the commanded angle, torque-limited. The gains are in
/// N·m/rad (as PyBullet's), the same in both engines.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Servo {
    pub stiffness_nm_per_rad: f64,
    pub damping_nms_per_rad: f64,
    pub max_torque_nm: f64,
}

pub const SERVO: Servo = Servo { stiffness_nm_per_rad: 5.0, damping_nms_per_rad: 0.1, max_torque_nm: 1.0 };

/// Friction coefficient of the hand's links. The object's own coefficient is the contact's:
/// rapier takes the smaller of the two, PyBullet multiplies them (its hand links get 1).
pub const FINGER_FRICTION: f64 = 2.0;

/// Step boundaries of the phases: `seq < grasp_end` is the grasp, `seq < stabilise_end` the
/// stabilisation, `seq < total_steps` manipulation; state `total_steps` is the last (done).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct PhaseSteps {
    pub grasp_end: u64,
    pub stabilise_end: u64,
    pub total_steps: u64,
}

impl PhaseSteps {
    /// The phases of `task`'s episode under `timing`.
    pub fn of(task: crate::task::Task, timing: &crate::config::TimingConfig) -> Self {
        let total_steps = (task.episode_s(timing) / timing.step_s).round() as u64;
        // The first step whose start time is past each boundary (as the step's time is seq × dt).
        let first_at = |t: f64| (0..=total_steps).find(|&k| k as f64 * timing.step_s >= t).unwrap_or(total_steps);
        Self {
            grasp_end: first_at(timing.grasp_s),
            stabilise_end: first_at(timing.grasp_s + timing.stabilise_s),
            total_steps,
        }
    }

    pub fn phase_at(&self, seq: u64) -> Phase {
        if seq >= self.total_steps {
            Phase::Done
        } else if seq < self.grasp_end {
            Phase::Grasp
        } else if seq < self.stabilise_end {
            Phase::Stabilise
        } else {
            Phase::Manipulate
        }
    }
}

/// One episode's setup.
#[derive(Debug, Clone, Serialize)]
pub struct Scenario {
    pub frame_version: u32,
    pub iceoryx2_version: &'static str,
    /// The hand model, URDF text (link and joint names as in [`JOINT_NAMES`]).
    pub hand_urdf: &'static str,
    pub joint_names: [&'static str; JOINTS],
    pub joint_limits_rad: [(f64, f64); JOINTS],
    /// The palm's pose in the world (the grasp centre is the world origin).
    pub palm_in_world: Pose,
    /// The hand's posture at the start: fingertips `PREGRASP_CLEARANCE_M` off the object.
    pub initial_joint_angles_rad: [f64; JOINTS],
    pub object: ObjectSpec,
    /// The object's starting pose in the world; fixed there through the grasp phase.
    pub object_pose_world: Pose,
    pub step_s: f64,
    pub phases: PhaseSteps,
    /// (Each engine's solver settings are its own: rapier's in `scene::SimSettings`, the
    /// bridge's in `bridge_pybullet/scene.py`.)
    pub servo: Servo,
    pub finger_friction: f64,
    /// Gravity in the world frame, m/s² (`--gravity`).
    pub gravity_m_s2: [f64; 3],
    /// What the fingertips' force readings measure (`sensing.force_reading`).
    pub force_reading: crate::config::ForceReading,
    /// MuJoCo's friction cone (`engine.friction_cone`).
    pub friction_cone: crate::config::FrictionCone,
}

impl Scenario {
    pub fn new(
        object: &ObjectSpec,
        task: crate::task::Task,
        timing: &crate::config::TimingConfig,
        gravity: Gravity,
    ) -> Result<Self, Unreachable> {
        Self::with_spread(object, task, timing, gravity, None)
    }

    /// [`Self::new`] with the fingertips waiting `spread_m` apart along the object, if given
    /// (else as far as its length allows).
    fn with_spread(
        object: &ObjectSpec,
        task: crate::task::Task,
        timing: &crate::config::TimingConfig,
        gravity: Gravity,
        spread_m: Option<f64>,
    ) -> Result<Self, Unreachable> {
        let hand = HandModel::shadow();
        let initial = crate::hand::pregrasp_posture_spread(
            &hand,
            object.half_width_y_m(),
            object.half_length_z_m(),
            PREGRASP_CLEARANCE_M,
            &object.name,
            Some(spread_m.unwrap_or_else(|| finger_spread_m(object.half_length_z_m(), task.sweep_along_spread_m()))),
        )?;
        let y = object_placement_m(object.half_width_y_m());
        Ok(Self {
            frame_version: inhand_frames::FRAME_VERSION,
            iceoryx2_version: inhand_frames::ICEORYX2_VERSION,
            hand_urdf: HAND_URDF,
            joint_names: JOINT_NAMES,
            joint_limits_rad: hand.joint_limits(),
            palm_in_world: Pose::from_isometry(&palm_in_world()),
            initial_joint_angles_rad: initial,
            object: object.clone(),
            object_pose_world: Pose { position_m: [0.0, y, 0.0], orientation_xyzw: [0.0, 0.0, 0.0, 1.0] },
            step_s: timing.step_s,
            phases: PhaseSteps::of(task, timing),
            servo: SERVO,
            finger_friction: FINGER_FRICTION,
            gravity_m_s2: gravity.world_m_s2(),
            force_reading: crate::config::ForceReading::Normal,
            friction_cone: crate::config::FrictionCone::Elliptic,
        })
    }

    pub fn for_episode(episode: &Episode) -> Result<Self, Unreachable> {
        let config = &episode.config;
        let spread = Some(config.grasp.finger_spread_m).filter(|&s| s > 0.0);
        let scenario = Self::with_spread(&episode.object, episode.task, &config.timing, episode.gravity, spread)?;
        Ok(Self { force_reading: config.sensing.force_reading, friction_cone: config.engine.friction_cone, ..scenario })
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_controllers_servo_stiffness_is_the_scenarios() {
        let configured = crate::config::ControllerConfig::default().servo_stiffness_nm_per_rad;
        assert_eq!(configured, super::SERVO.stiffness_nm_per_rad);
    }
}
