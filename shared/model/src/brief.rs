//! What a controller may know of its episode, and no more: the task and its reference, the
//! timing and phases, the hand (joint names, limits, the palm's pose) and the configuration.
//! Nothing of the object (shape, size, mass, friction, where it starts) is in it: this is
//! what `inhand episode` gives a Python controller's `reset` and the Gymnasium environment.

use crate::config::InhandConfig;
use crate::episode::Episode;
use crate::hand::{FINGER_NAMES, HandModel, JOINT_NAMES, palm_in_world};
use crate::scenario::PhaseSteps;
use inhand_frames::{FINGERS, JOINTS, Pose};
use serde::Serialize;

/// An episode as its controller sees it.
#[derive(Debug, Clone, Serialize)]
pub struct Brief {
    /// translate-y, rotate-y or figure-eight.
    pub task: &'static str,
    /// ramp or step.
    pub reference: &'static str,
    /// The control cycle (s): cycle `k`'s state is of time `k × step_s`.
    pub step_s: f64,
    pub phases: PhaseSteps,
    pub episode_s: f64,
    pub joint_names: [&'static str; JOINTS],
    pub joint_limits_rad: [(f64, f64); JOINTS],
    pub finger_names: [&'static str; FINGERS],
    /// The palm's pose in the world: sensed poses and locations are in the palm's frame.
    pub palm_in_world: Pose,
    /// The reference's displacement at each manipulate cycle `k` (time `k × step_s` after the
    /// manipulation began), in world axes: the start pose moved by `translation_m`, and turned
    /// by `rotation_xyzw` about a world axis through the object's origin.
    pub displacement: Displacements,
    /// Gravity in the world, m/s².
    pub gravity_m_s2: [f64; 3],
    /// The whole configuration (JSON), as inhand's controller module takes it.
    pub config: InhandConfig,
}

#[derive(Debug, Clone, Serialize)]
pub struct Displacements {
    pub translation_m: Vec<[f64; 3]>,
    pub rotation_xyzw: Vec<[f64; 4]>,
}

impl Brief {
    pub fn of(episode: &Episode) -> Self {
        let timing = &episode.config.timing;
        let task = episode.task;
        let phases = PhaseSteps::of(task, timing);
        let manipulate = phases.total_steps - phases.stabilise_end;
        let (translation_m, rotation_xyzw) = (0..manipulate)
            .map(|k| {
                let (shift, turn) = task.displacement(k as f64 * timing.step_s, timing);
                ([shift.x, shift.y, shift.z], [turn.i, turn.j, turn.k, turn.w])
            })
            .unzip();
        Self {
            task: task.name(),
            reference: task.reference(timing).name(),
            step_s: timing.step_s,
            phases,
            episode_s: task.episode_s(timing),
            joint_names: JOINT_NAMES,
            joint_limits_rad: HandModel::shadow().joint_limits(),
            finger_names: FINGER_NAMES,
            palm_in_world: Pose::from_isometry(&palm_in_world()),
            displacement: Displacements { translation_m, rotation_xyzw },
            gravity_m_s2: episode.gravity.world_m_s2(),
            config: episode.config.clone(),
        }
    }
}
