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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Preset;
    use crate::gravity::Gravity;
    use crate::object::ObjectSpec;
    use crate::task::Task;

    fn brief(object: &str) -> String {
        let episode = Episode {
            object: ObjectSpec::resolve(object).expect("a preset"),
            task: Task::FigureEight,
            pos_noise_m: 0.0,
            force_noise_n: 0.0,
            seed: 1,
            config: Preset::Inhand.config(),
            gravity: Gravity::Axis,
        };
        serde_json::to_string(&Brief::of(&episode)).expect("plain data")
    }

    #[test]
    fn the_brief_is_the_same_whatever_the_object() {
        let (sphere, cylinder, block) = (brief("sphere"), brief("cylinder"), brief("box"));
        assert_eq!(sphere, cylinder);
        assert_eq!(sphere, block);
        // No key of the object's own description appears.
        let object = serde_json::to_value(ObjectSpec::resolve("box").unwrap()).unwrap();
        let keys: Vec<&String> = object.as_object().expect("a table").keys().collect();
        assert!(!keys.is_empty());
        for key in keys {
            assert!(!sphere.contains(&format!("\"{key}\"")), "the brief names the object's {key}");
        }
    }

    #[test]
    fn the_displacement_is_the_tasks_at_each_manipulate_cycle() {
        let episode = Episode {
            object: ObjectSpec::resolve("cylinder").unwrap(),
            task: Task::TranslateY,
            pos_noise_m: 0.0,
            force_noise_n: 0.0,
            seed: 1,
            config: Preset::Inhand.config(),
            gravity: Gravity::Axis,
        };
        let b = Brief::of(&episode);
        let cycles = (b.phases.total_steps - b.phases.stabilise_end) as usize;
        assert_eq!(b.displacement.translation_m.len(), cycles);
        let timing = &episode.config.timing;
        let k = cycles / 2;
        let (shift, _) = Task::TranslateY.displacement(k as f64 * timing.step_s, timing);
        assert_eq!(b.displacement.translation_m[k], [shift.x, shift.y, shift.z]);
        assert_eq!(b.displacement.translation_m[0], [0.0, 0.0, 0.0]);
    }
}
