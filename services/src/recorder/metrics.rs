//! Episode metrics of DESIGN §4, computed from the true (noise-free) object pose and the
//! simulator's ground truth, never from what the controller sensed.

use inhand_shared::frames::{FINGERS, GroundTruth, JointCommand, Phase};
use inhand_shared::hand::palm_in_world;
use inhand_shared::task::Task;
use nalgebra::{Isometry3, Vector3};
use serde::Serialize;

/// Failure classes of DESIGN §4.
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
        // A motion that ends where it started (the figure eight) is judged against its scale.
        let denominator = if self.last_commanded > 1e-9 { self.last_commanded } else { task.scale() };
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
