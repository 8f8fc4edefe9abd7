//! Episode metrics (final and tracking error ratios, success, the failure class), computed
//! from the true (noise-free) object pose and the simulator's ground truth, never from what
//! the controller sensed.

use inhand_shared::frames::{FINGERS, GroundTruth, JointCommand, Phase};
use inhand_shared::hand::palm_in_world;
use inhand_shared::task::Task;
use nalgebra::{Isometry3, Vector3};
use serde::Serialize;

/// Failure classes, in the order every report lists them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Failure {
    Grasp,
    FingerCollision,
    SurfaceChange,
    ObjectLost,
    Timeout,
    ComponentDied,
}

/// Consecutive steps a condition must persist to count (filters one-step contact flicker).
const PERSIST_STEPS: u32 = 50;
/// A fingertip's contact normal turning this far in the object frame means another face: past
/// 45° the normal at a box's edge is nearer the neighbouring face's than its own.
const SURFACE_CHANGE_RAD: f64 = std::f64::consts::FRAC_PI_4;
/// The object this far from its reference is lost.
const LOST_DISTANCE_M: f64 = 0.02;

/// Accumulates one episode's truth and commands.
#[derive(Debug, Default)]
pub struct EpisodeMetrics {
    task: Option<Task>,
    start_world: Option<Isometry3<f64>>,
    errors: Vec<f64>,
    last_error_vector: f64,
    last_commanded: f64,
    contacts_at_release: Option<usize>,
    collision_steps: u32,
    lost_steps: u32,
    normals_at_start: [Option<Vector3<f64>>; FINGERS],
    failure: Option<Failure>,
    pub cycles: u64,
    pub sim_time_s: f64,
}

/// The figures `summary.json` reports.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Outcome {
    pub success: bool,
    pub failure: Option<Failure>,
    pub final_error_ratio: f64,
    pub max_tracking_error_ratio: f64,
    pub rms_tracking_error_ratio: f64,
    pub cycles: u64,
    pub sim_time_s: f64,
}

impl EpisodeMetrics {
    pub fn new(task: Task) -> Self {
        Self { task: Some(task), ..Self::default() }
    }

    fn fail(&mut self, failure: Failure) {
        self.failure.get_or_insert(failure);
    }

    /// Adds one step: the truth of state `k` and the command that answered it.
    pub fn add(&mut self, truth: &GroundTruth, command: &JointCommand) {
        let task = self.task.expect("constructed with a task");
        self.cycles += 1;
        self.sim_time_s = truth.header.sim_time_ns as f64 * 1e-9;
        let touching = truth.contacts.iter().filter(|c| c.in_contact != 0).count();
        match truth.header.phase() {
            Some(Phase::Stabilise) if self.contacts_at_release.is_none() => {
                self.contacts_at_release = Some(touching);
                if touching < FINGERS {
                    self.fail(Failure::Grasp);
                }
            }
            Some(Phase::Manipulate) => {
                let object = truth.object_pose_world.to_isometry();
                let start = *self.start_world.get_or_insert(object);
                let reference = palm_in_world() * command.reference_pose_palm.to_isometry();
                let (error, commanded) = if task.is_rotation() {
                    let achieved = object.rotation * start.rotation.inverse();
                    let wanted = reference.rotation * start.rotation.inverse();
                    (achieved.angle_to(&wanted), wanted.angle())
                } else {
                    let achieved = object.translation.vector - start.translation.vector;
                    let wanted = reference.translation.vector - start.translation.vector;
                    ((achieved - wanted).norm(), wanted.norm())
                };
                self.errors.push(error / task.scale());
                self.last_error_vector = error;
                self.last_commanded = commanded;

                let far = (object.translation.vector - reference.translation.vector).norm() > LOST_DISTANCE_M;
                self.lost_steps = if touching < 2 || far { self.lost_steps + 1 } else { 0 };
                if self.lost_steps >= PERSIST_STEPS {
                    self.fail(Failure::ObjectLost);
                }
                self.collision_steps = if truth.finger_collisions != 0 { self.collision_steps + 1 } else { 0 };
                if self.collision_steps >= PERSIST_STEPS {
                    self.fail(Failure::FingerCollision);
                }
                for (i, contact) in truth.contacts.iter().enumerate() {
                    if contact.in_contact == 0 {
                        continue;
                    }
                    let n = Vector3::from(contact.normal_object);
                    let first = *self.normals_at_start[i].get_or_insert(n);
                    if first.angle(&n) > SURFACE_CHANGE_RAD {
                        self.fail(Failure::SurfaceChange);
                    }
                }
            }
            _ => {}
        }
    }

    pub fn outcome(&self) -> Outcome {
        let max = self.errors.iter().copied().fold(0.0, f64::max);
        let rms = if self.errors.is_empty() {
            0.0
        } else {
            (self.errors.iter().map(|e| e * e).sum::<f64>() / self.errors.len() as f64).sqrt()
        };
        let task = self.task.expect("constructed with a task");
        // A motion that ends where it started (the figure eight) is judged against its scale,
        // also when its reference ends microns off the start: the controller takes the start
        // from the sensed pose, which a chattering engine (PyBullet) moves by that much.
        let denominator = if self.last_commanded > 0.5 * task.scale() { self.last_commanded } else { task.scale() };
        let final_error_ratio = if self.errors.is_empty() { f64::NAN } else { self.last_error_vector / denominator };
        let failure = if self.errors.is_empty() { self.failure.or(Some(Failure::Timeout)) } else { self.failure };
        Outcome {
            success: failure.is_none() && final_error_ratio <= 0.2,
            failure,
            final_error_ratio,
            max_tracking_error_ratio: max,
            rms_tracking_error_ratio: rms,
            cycles: self.cycles,
            sim_time_s: self.sim_time_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use inhand_shared::frames::{FrameHeader, GroundTruth, JointCommand, Pose, TrueContact};
    use nalgebra::{Isometry3, Translation3};

    /// One manipulate step: the object at `object_y`, the reference at `reference_y` (world).
    fn step(metrics: &mut EpisodeMetrics, seq: u64, object_y: f64, reference_y: f64) {
        let header = FrameHeader { seq, phase: Phase::Manipulate as u32, ..FrameHeader::ZERO };
        let at = |y: f64| Isometry3::from_parts(Translation3::new(0.0, y, 0.0), Default::default());
        let touching = TrueContact { in_contact: 1, normal_object: [0.0, 1.0, 0.0], ..TrueContact::NONE };
        let truth = GroundTruth {
            header,
            object_pose_world: Pose::from_isometry(&at(object_y)),
            contacts: [touching; FINGERS],
            ..zeroed_truth()
        };
        let command = JointCommand {
            header,
            target_joint_angles_rad: [0.0; inhand_shared::frames::JOINTS],
            reference_pose_palm: Pose::from_isometry(&(palm_in_world().inverse() * at(reference_y))),
            planned_force_n: [1.0; FINGERS],
        };
        metrics.add(&truth, &command);
    }

    fn zeroed_truth() -> GroundTruth {
        GroundTruth {
            header: FrameHeader::ZERO,
            object_pose_world: Pose::IDENTITY,
            object_linear_velocity_m_s: [0.0; 3],
            object_angular_velocity_rad_s: [0.0; 3],
            contacts: [TrueContact::NONE; FINGERS],
            finger_collisions: 0,
            non_tip_object_contacts: 0,
            object_fixed: 0,
            late_commands: 0,
            deadline_misses: 0,
            stale_steps: 0,
            step_lateness_ns: 0,
        }
    }

    #[test]
    fn a_closed_motion_is_judged_against_its_scale_even_when_its_reference_ends_microns_off() {
        let task = Task::FigureEight;
        for reference_end in [0.0, 1e-5] {
            let mut metrics = EpisodeMetrics::new(task);
            step(&mut metrics, 0, 0.0, 0.0);
            step(&mut metrics, 1, 0.0005, reference_end);
            let expected = (0.0005 - reference_end) / task.scale();
            let got = metrics.outcome().final_error_ratio;
            assert!((got - expected).abs() < 1e-9, "reference ends {reference_end}: {got} vs {expected}");
        }
    }

    #[test]
    fn an_open_motion_is_judged_against_what_it_commanded() {
        let mut metrics = EpisodeMetrics::new(Task::TranslateY);
        step(&mut metrics, 0, 0.0, 0.0);
        step(&mut metrics, 1, 0.0045, 0.005);
        assert!((metrics.outcome().final_error_ratio - 0.1).abs() < 1e-9);
    }
}
