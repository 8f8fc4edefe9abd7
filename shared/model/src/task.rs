//! The manipulation tasks (translate-y, rotate-y, figure-eight) and their reference trajectories.
//!
//! A reference is a displacement of the object relative to its pose when the manipulate phase
//! starts, expressed in world axes: the user's instruction, not knowledge of the object.

use crate::config::{Reference, TimingConfig};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// A task's name as the CLI spells it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Task {
    /// 0.5 cm along world y: a smooth ramp, then hold.
    TranslateY,
    /// 0.2 rad about world y through the object's origin: ramp, then hold.
    RotateY,
    /// A figure eight 1 cm high (z) and 0.5 cm wide (x), in the world x–z plane.
    FigureEight,
}

pub const TRANSLATE_Y_M: f64 = 0.005;
pub const ROTATE_Y_RAD: f64 = 0.2;
pub const FIGURE_EIGHT_HEIGHT_M: f64 = 0.01;
pub const FIGURE_EIGHT_WIDTH_M: f64 = 0.005;

impl Task {
    pub const ALL: [Task; 3] = [Task::TranslateY, Task::RotateY, Task::FigureEight];

    pub fn name(self) -> &'static str {
        match self {
            Task::TranslateY => "translate-y",
            Task::RotateY => "rotate-y",
            Task::FigureEight => "figure-eight",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.name() == name)
    }

    /// The scale tracking errors are divided by: metres, or radians for rotations.
    pub fn scale(self) -> f64 {
        match self {
            Task::TranslateY => TRANSLATE_Y_M,
            Task::RotateY => ROTATE_Y_RAD,
            Task::FigureEight => FIGURE_EIGHT_HEIGHT_M,
        }
    }

    /// How far the reference carries the object along world z, the fingers' spread (m): the
    /// fingers' abduction joints must cover it.
    pub fn sweep_along_spread_m(self) -> f64 {
        match self {
            Task::FigureEight => FIGURE_EIGHT_HEIGHT_M,
            Task::TranslateY | Task::RotateY => 0.0,
        }
    }

    /// True when errors are angles.
    pub fn is_rotation(self) -> bool {
        self == Task::RotateY
    }

    /// Time from the start of the manipulate phase to the end of the motion.
    pub fn motion_s(self, timing: &TimingConfig) -> f64 {
        match self {
            Task::FigureEight => timing.figure_eight_s,
            _ => timing.motion_s,
        }
    }

    /// Length of the manipulate phase: the motion, then the hold.
    pub fn manipulate_s(self, timing: &TimingConfig) -> f64 {
        self.motion_s(timing) + timing.hold_s
    }

    /// The simulated length of a whole episode of this task: grasp, stabilise, manipulate.
    pub fn episode_s(self, timing: &TimingConfig) -> f64 {
        timing.grasp_s + timing.stabilise_s + self.manipulate_s(timing)
    }

    /// The reference's shape for this task: the figure eight is always a trajectory.
    pub fn reference(self, timing: &TimingConfig) -> Reference {
        if self == Task::FigureEight { Reference::Ramp } else { timing.reference }
    }

    /// Time into the manipulate phase from which tracking errors count: after a step, the
    /// settling time; a ramp or the figure eight is tracked throughout.
    pub fn tracking_from_s(self, timing: &TimingConfig) -> f64 {
        match self.reference(timing) {
            Reference::Step => timing.step_settle_s,
            Reference::Ramp => 0.0,
        }
    }

    /// The commanded displacement `t` seconds into the manipulate phase: a translation in world
    /// axes and a rotation about a world axis through the object's origin.
    pub fn displacement(self, t: f64, timing: &TimingConfig) -> (Vector3<f64>, UnitQuaternion<f64>) {
        let s = match self.reference(timing) {
            Reference::Step => 1.0,
            Reference::Ramp => smoothstep(t / self.motion_s(timing)),
        };
        match self {
            Task::TranslateY => (Vector3::new(0.0, TRANSLATE_Y_M * s, 0.0), UnitQuaternion::identity()),
            Task::RotateY => (Vector3::zeros(), UnitQuaternion::from_axis_angle(&Vector3::y_axis(), ROTATE_Y_RAD * s)),
            Task::FigureEight => {
                let phi = std::f64::consts::TAU * s;
                let x = 0.5 * FIGURE_EIGHT_WIDTH_M * (2.0 * phi).sin();
                let z = 0.5 * FIGURE_EIGHT_HEIGHT_M * phi.sin();
                (Vector3::new(x, 0.0, z), UnitQuaternion::identity())
            }
        }
    }

    /// The reference pose in the world: `start` displaced as [`Self::displacement`] says.
    pub fn reference_world(self, start_world: &Isometry3<f64>, t: f64, timing: &TimingConfig) -> Isometry3<f64> {
        let (shift, turn) = self.displacement(t, timing);
        Isometry3::from_parts(Translation3::from(start_world.translation.vector + shift), turn * start_world.rotation)
    }
}

/// Minimum-jerk ramp from 0 to 1 over `x` in 0 … 1.
pub fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn references_start_at_rest_and_reach_their_scale() {
        let timing = TimingConfig::default();
        for task in Task::ALL {
            let (shift, turn) = task.displacement(0.0, &timing);
            assert!(shift.norm() < 1e-12 && turn.angle() < 1e-12, "{task:?} starts displaced");
            assert_eq!(Task::from_name(task.name()), Some(task));
        }
        let end = timing.motion_s;
        assert!((Task::TranslateY.displacement(end, &timing).0.y - 0.005).abs() < 1e-12);
        assert!((Task::RotateY.displacement(end, &timing).1.angle() - 0.2).abs() < 1e-12);
        // The figure eight spans its height and width and returns to the start.
        let points: Vec<Vector3<f64>> = (0..=1000)
            .map(|k| Task::FigureEight.displacement(k as f64 * timing.figure_eight_s / 1000.0, &timing).0)
            .collect();
        let span = |f: fn(&Vector3<f64>) -> f64| {
            points.iter().map(f).fold(f64::MIN, f64::max) - points.iter().map(f).fold(f64::MAX, f64::min)
        };
        assert!((span(|p| p.z) - 0.01).abs() < 1e-6);
        assert!((span(|p| p.x) - 0.005).abs() < 1e-6);
        assert!(points.last().unwrap().norm() < 1e-12);
    }

    #[test]
    fn a_step_is_the_whole_displacement_from_the_first_cycle_and_the_eight_stays_a_trajectory() {
        let timing = TimingConfig { reference: Reference::Step, ..TimingConfig::default() };
        assert_eq!(Task::TranslateY.displacement(0.0, &timing).0.y, TRANSLATE_Y_M);
        assert!((Task::RotateY.displacement(0.0, &timing).1.angle() - ROTATE_Y_RAD).abs() < 1e-12);
        assert!(Task::FigureEight.displacement(0.0, &timing).0.norm() < 1e-12);
        assert_eq!(Task::TranslateY.tracking_from_s(&timing), timing.step_settle_s);
        assert_eq!(Task::FigureEight.tracking_from_s(&timing), 0.0);
        assert_eq!(Task::TranslateY.tracking_from_s(&TimingConfig::default()), 0.0);
    }
}
