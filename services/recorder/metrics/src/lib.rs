//! Episode metrics (final and tracking error ratios, success, the failure class, the drift off
//! the task's axis, contacts lost), computed from the true (noise-free) object pose and the
//! simulator's ground truth, never from what the controller sensed.
//!
//! The grasp (the first stage, the object fixed) is judged over a window around the release:
//! every fingertip must touch in [`GRASP_HOLD_SHARE`] of the cycles from
//! [`GRASP_WINDOW_BEFORE_S`] before the release to [`GRASP_WINDOW_AFTER_S`] after it, so that
//! one flickering sample neither fails a held grasp nor passes a contact that is not there.
//! What goes wrong later in the stabilisation is the later stage's failure.

mod margins;

pub use margins::{JointMargin, JointMargins, MarginTally, NEAR_LIMIT_RAD, worst_joint};

use inhand_frames::{FINGERS, GroundTruth, JointCommand, Phase};
use inhand_model::config::TimingConfig;
use inhand_model::task::Task;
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

impl Failure {
    /// The class's name, as `summary.json` spells it.
    pub fn name(self) -> &'static str {
        match self {
            Failure::Grasp => "grasp",
            Failure::FingerCollision => "finger_collision",
            Failure::SurfaceChange => "surface_change",
            Failure::ObjectLost => "object_lost",
            Failure::Timeout => "timeout",
            Failure::ComponentDied => "component_died",
        }
    }
}

/// Consecutive steps a condition must persist to count (filters one-step contact flicker).
const PERSIST_STEPS: u32 = 50;
/// A fingertip's contact normal turning this far in the object frame means another face: past
/// 45° the normal at a box's edge is nearer the neighbouring face's than its own.
const SURFACE_CHANGE_RAD: f64 = std::f64::consts::FRAC_PI_4;
/// The largest final error, over the task's scale or the motion asked for, of a success (the
/// paper's bound).
pub const SUCCESS_ERROR_RATIO: f64 = 0.2;
/// The object this far from its reference is lost.
pub const LOST_DISTANCE_M: f64 = 0.02;
/// The grasp window: this long before the release and this long after it.
pub const GRASP_WINDOW_BEFORE_S: f64 = 0.1;
pub const GRASP_WINDOW_AFTER_S: f64 = 0.01;
/// The share of the grasp window each fingertip must touch in.
pub const GRASP_HOLD_SHARE: f64 = 0.8;
/// A fingertip that touched after the release and not in this last stretch of the episode
/// has lost its contact for good.
pub const CONTACT_LOST_FOR_S: f64 = 0.1;

/// Each fingertip's touches over the grasp window.
#[derive(Debug, Default)]
struct GraspWindow {
    /// The last grasp-phase samples, at most the window's part before the release.
    before: std::collections::VecDeque<[bool; FINGERS]>,
    /// Samples since the release, up to the window's part after it.
    after: usize,
    touches: [usize; FINGERS],
    decided: bool,
}

impl GraspWindow {
    fn samples(&self) -> usize {
        self.before.len() + self.after
    }

    /// Whether every fingertip touched for the required share of the samples so far.
    fn held(&self) -> bool {
        let need = GRASP_HOLD_SHARE * self.samples() as f64;
        self.samples() > 0 && self.touches.iter().all(|&t| t as f64 >= need)
    }
}
/// Accumulates one episode's truth and commands.
#[derive(Debug, Default)]
pub struct EpisodeMetrics {
    task: Option<Task>,
    /// Cycles of the grasp window before and after the release, and the manipulate cycles
    /// before tracking errors count.
    window: (usize, usize),
    tracking_from: u64,
    timing: TimingConfig,
    /// The object's true pose and the sim time when the manipulation began.
    start: Option<(Isometry3<f64>, u64)>,
    manipulate_cycles: u64,
    errors: Vec<f64>,
    last_error_vector: f64,
    last_commanded: f64,
    /// Off-axis drift at the end and its largest value: radians for translation tasks,
    /// metres for rotations.
    drift: (f64, f64),
    grasp: GraspWindow,
    /// The last simulated time each fingertip touched after the release.
    last_touch_s: [Option<f64>; FINGERS],
    collision_steps: u32,
    lost_steps: u32,
    normals_at_start: [Option<Vector3<f64>>; FINGERS],
    failure: Option<Failure>,
    max_grip_n: f64,
    /// The object's true position when it was released and at the hold's last step (world).
    hold: Option<(Vector3<f64>, Vector3<f64>)>,
    pub cycles: u64,
    pub sim_time_s: f64,
}

/// A number JSON wrote as null (serde_json's NaN and infinities) read back as NaN.
fn null_is_nan<'de, D: serde::Deserializer<'de>>(deserializer: D) -> Result<f64, D::Error> {
    Ok(<Option<f64> as serde::Deserialize>::deserialize(deserializer)?.unwrap_or(f64::NAN))
}

/// The figures `summary.json` reports.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Outcome {
    pub success: bool,
    pub failure: Option<Failure>,
    // An episode cut short has no final error (NaN, written as JSON's null): read back as NaN.
    #[serde(deserialize_with = "null_is_nan")]
    pub final_error_ratio: f64,
    #[serde(deserialize_with = "null_is_nan")]
    pub max_tracking_error_ratio: f64,
    #[serde(deserialize_with = "null_is_nan")]
    pub rms_tracking_error_ratio: f64,
    pub cycles: u64,
    #[serde(deserialize_with = "null_is_nan")]
    pub sim_time_s: f64,
    /// Translation tasks: the angle the object turned by, at the end and at most (rad).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation_drift_rad: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_orientation_drift_rad: Option<f64>,
    /// Rotation tasks: how far the object's origin moved off its reference, at the end and at
    /// most (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub translation_drift_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_translation_drift_m: Option<f64>,
    /// Fingertips that touched after the release and lost their contact for good (none in the
    /// last [`CONTACT_LOST_FOR_S`]), also when the object stayed held.
    #[serde(default)]
    pub contacts_lost: u32,
    /// The largest mean planned contact force (the grip) the controller asked for: above its
    /// `grip_force_n`, the load-adaptive grip sensed slip or lifted for the release, or the
    /// plan carried a load.
    #[serde(default, deserialize_with = "null_is_nan")]
    pub max_grip_n: f64,
    /// How far the object moved along the contact normals (world y, the grasp axis from the
    /// thumb to the fingers) while held at its release pose: from the release to the hold's
    /// last step (m, signed). A weight along the normals shows here as sag.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hold_sag_m: Option<f64>,
}

impl EpisodeMetrics {
    pub fn new(task: Task, timing: &TimingConfig) -> Self {
        let cycles = |s: f64| (s / timing.step_s).round();
        Self {
            task: Some(task),
            window: (cycles(GRASP_WINDOW_BEFORE_S).max(1.0) as usize, cycles(GRASP_WINDOW_AFTER_S).max(1.0) as usize),
            tracking_from: cycles(task.tracking_from_s(timing)) as u64,
            timing: timing.clone(),
            ..Self::default()
        }
    }

    /// Counts one sample into the grasp window; decides the grasp once the window is full.
    fn grasp_sample(&mut self, phase: Option<Phase>, touching: [bool; FINGERS]) {
        let w = &mut self.grasp;
        if w.decided {
            return;
        }
        if phase == Some(Phase::Grasp) {
            if w.before.len() == self.window.0
                && let Some(old) = w.before.pop_front()
            {
                (0..FINGERS).for_each(|i| w.touches[i] -= usize::from(old[i]));
            }
            w.before.push_back(touching);
        } else {
            w.after += 1;
        }
        (0..FINGERS).for_each(|i| w.touches[i] += usize::from(touching[i]));
        if w.after >= self.window.1 {
            self.decide_grasp();
        }
    }

    fn decide_grasp(&mut self) {
        // Not before the release: the window's part after it has not begun.
        if self.grasp.decided || self.grasp.after == 0 {
            return;
        }
        self.grasp.decided = true;
        if !self.grasp.held() {
            // What fails after a failed grasp is its consequence.
            self.failure = Some(Failure::Grasp);
        }
    }

    fn fail(&mut self, failure: Failure) {
        self.failure.get_or_insert(failure);
    }

    /// Adds one step: the truth of state `k` and the command that answered it.
    pub fn add(&mut self, truth: &GroundTruth, command: &JointCommand) {
        self.cycles += 1;
        self.sim_time_s = truth.header.sim_time_ns as f64 * 1e-9;
        let grip_n = command.planned_force_n.iter().sum::<f64>() / FINGERS as f64;
        self.max_grip_n = self.max_grip_n.max(grip_n);
        let touches: [bool; FINGERS] = std::array::from_fn(|i| truth.contacts[i].in_contact != 0);
        let touching = touches.iter().filter(|t| **t).count();
        let phase = truth.header.phase();
        if matches!(phase, Some(Phase::Stabilise | Phase::Manipulate)) {
            for i in (0..FINGERS).filter(|&i| touches[i]) {
                self.last_touch_s[i] = Some(self.sim_time_s);
            }
            // A collision of the fingers counts from the release on.
            self.collision_steps = if truth.finger_collisions != 0 { self.collision_steps + 1 } else { 0 };
            if self.collision_steps >= PERSIST_STEPS {
                self.fail(Failure::FingerCollision);
            }
        }
        if matches!(phase, Some(Phase::Grasp | Phase::Stabilise | Phase::Manipulate)) {
            self.grasp_sample(phase, touches);
        }
        if phase == Some(Phase::Stabilise) {
            let position = Vector3::from(truth.object_pose_world.position_m);
            let (released, _) = self.hold.get_or_insert((position, position));
            self.hold = Some((*released, position));
        }
        if phase == Some(Phase::Manipulate) {
            self.manipulate_sample(truth, touching);
        }
    }

    /// The errors, drift, loss and surface checks of one manipulate step. The reference is the
    /// task's motion from where the object truly was when the manipulation began: the
    /// controller's own reference starts from its estimate of that pose, whose error is the
    /// tracker's, not the manipulation's.
    fn manipulate_sample(&mut self, truth: &GroundTruth, touching: usize) {
        let task = self.task.expect("constructed with a task");
        let object = truth.object_pose_world.to_isometry();
        let now_ns = truth.header.sim_time_ns;
        let (start, start_ns) = *self.start.get_or_insert((object, now_ns));
        let t = now_ns.saturating_sub(start_ns) as f64 * 1e-9;
        let reference = task.reference_world(&start, t, &self.timing);
        let (error, commanded, drift) = if task.is_rotation() {
            let achieved = object.rotation * start.rotation.inverse();
            let wanted = reference.rotation * start.rotation.inverse();
            let off = (object.translation.vector - reference.translation.vector).norm();
            (achieved.angle_to(&wanted), wanted.angle(), off)
        } else {
            let achieved = object.translation.vector - start.translation.vector;
            let wanted = reference.translation.vector - start.translation.vector;
            let turned = object.rotation.angle_to(&reference.rotation);
            ((achieved - wanted).norm(), wanted.norm(), turned)
        };
        // After a step, the settling time passes before the tracking error counts.
        if self.manipulate_cycles >= self.tracking_from {
            self.errors.push(error / task.scale());
        }
        self.manipulate_cycles += 1;
        self.drift = (drift, self.drift.1.max(drift));
        self.last_error_vector = error;
        self.last_commanded = commanded;

        let far = (object.translation.vector - reference.translation.vector).norm() > LOST_DISTANCE_M;
        self.lost_steps = if touching < 2 || far { self.lost_steps + 1 } else { 0 };
        if self.lost_steps >= PERSIST_STEPS {
            self.fail(Failure::ObjectLost);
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

    /// The failure class the steps added so far show, if any: what ends an episode early (the
    /// Gymnasium environment's `terminated`).
    pub fn failure(&self) -> Option<Failure> {
        self.failure
    }

    /// The last manipulate step's tracking error over the task's scale (none before the
    /// manipulation): the Gymnasium environment's reward.
    pub fn tracking_error_ratio(&self) -> Option<f64> {
        let task = self.task?;
        (self.manipulate_cycles > 0).then(|| self.last_error_vector / task.scale())
    }

    /// The episode's figures from what was added so far (a short episode's grasp is judged on
    /// the part of the window it reached).
    pub fn outcome(&mut self) -> Outcome {
        self.decide_grasp();
        let max = self.errors.iter().copied().fold(0.0, f64::max);
        let rms = if self.errors.is_empty() {
            0.0
        } else {
            (self.errors.iter().map(|e| e * e).sum::<f64>() / self.errors.len() as f64).sqrt()
        };
        let task = self.task.expect("constructed with a task");
        // A motion that ends where it started (the figure eight) is judged against its scale.
        let denominator = if self.last_commanded > 0.5 * task.scale() { self.last_commanded } else { task.scale() };
        let final_error_ratio = self.last_error_vector / denominator;
        let manipulated = self.manipulate_cycles > 0;
        let failure = if manipulated { self.failure } else { self.failure.or(Some(Failure::Timeout)) };
        let final_error_ratio = if manipulated { final_error_ratio } else { f64::NAN };
        let lost_before = self.sim_time_s - CONTACT_LOST_FOR_S;
        let contacts_lost = self.last_touch_s.iter().flatten().filter(|&&t| t < lost_before).count() as u32;
        let (rotation, translation) = match (manipulated, task.is_rotation()) {
            (false, _) => ((None, None), (None, None)),
            (true, false) => ((Some(self.drift.0), Some(self.drift.1)), (None, None)),
            (true, true) => ((None, None), (Some(self.drift.0), Some(self.drift.1))),
        };
        Outcome {
            success: failure.is_none() && final_error_ratio <= SUCCESS_ERROR_RATIO,
            failure,
            final_error_ratio,
            max_tracking_error_ratio: max,
            rms_tracking_error_ratio: rms,
            cycles: self.cycles,
            sim_time_s: self.sim_time_s,
            orientation_drift_rad: rotation.0,
            max_orientation_drift_rad: rotation.1,
            translation_drift_m: translation.0,
            max_translation_drift_m: translation.1,
            contacts_lost,
            max_grip_n: self.max_grip_n,
            hold_sag_m: self.hold.map(|(released, end)| end.y - released.y),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use inhand_frames::{FrameHeader, GroundTruth, JointCommand, Pose, TrueContact};
    use inhand_model::config::Reference;
    use inhand_model::hand::palm_in_world;
    use nalgebra::{Isometry3, Translation3};

    #[test]
    fn a_failure_class_is_named_as_the_summary_spells_it() {
        use Failure::*;
        for failure in [Grasp, FingerCollision, SurfaceChange, ObjectLost, Timeout, ComponentDied] {
            assert_eq!(serde_json::to_string(&failure).unwrap(), format!("\"{}\"", failure.name()));
        }
    }

    /// One manipulate step at `time_s`: the object at `object_y`, the controller's reference at
    /// `reference_y` (world).
    fn step(metrics: &mut EpisodeMetrics, time_s: f64, object_y: f64, reference_y: f64) {
        let sim_time_ns = (time_s * 1e9) as u64;
        let header = FrameHeader {
            seq: sim_time_ns / 1_000_000,
            sim_time_ns,
            phase: Phase::Manipulate as u32,
            ..FrameHeader::ZERO
        };
        let at = |y: f64| Isometry3::from_parts(Translation3::new(0.0, y, 0.0), Default::default());
        let touching = TrueContact { in_contact: 1, normal_object: [0.0, 1.0, 0.0], ..TrueContact::NONE };
        let truth = GroundTruth {
            header,
            object_pose_world: Pose::from_isometry(&at(object_y)),
            contacts: [touching; FINGERS],
            ..GroundTruth::ZERO
        };
        let command = JointCommand {
            header,
            target_joint_angles_rad: [0.0; inhand_frames::JOINTS],
            reference_pose_palm: Pose::from_isometry(&(palm_in_world().inverse() * at(reference_y))),
            planned_force_n: [1.0; FINGERS],
        };
        metrics.add(&truth, &command);
    }

    fn step_timing() -> TimingConfig {
        TimingConfig { reference: Reference::Step, step_settle_s: 0.0, ..TimingConfig::default() }
    }

    #[test]
    fn a_closed_motion_is_judged_against_its_scale() {
        let (task, timing) = (Task::FigureEight, TimingConfig::default());
        let mut metrics = EpisodeMetrics::new(task, &timing);
        step(&mut metrics, 1.0, 0.002, 0.002);
        // The eight's reference is back at the start at its end; the object is 0.5 mm off.
        step(&mut metrics, 1.0 + timing.figure_eight_s, 0.0025, 0.002);
        let got = metrics.outcome().final_error_ratio;
        assert!((got - 0.0005 / task.scale()).abs() < 1e-9, "{got}");
    }

    #[test]
    fn an_open_motion_is_judged_against_the_tasks_motion_from_the_true_start() {
        let mut metrics = EpisodeMetrics::new(Task::TranslateY, &step_timing());
        step(&mut metrics, 1.0, 0.001, 0.006);
        step(&mut metrics, 1.5, 0.0055, 0.006);
        assert!((metrics.outcome().final_error_ratio - 0.1).abs() < 1e-9);
    }

    #[test]
    fn the_controllers_estimate_of_the_start_does_not_count() {
        // The same motion of the object under two controllers whose references start 1 mm
        // apart (each from its own estimate of the start): the same errors.
        let outcome = |estimate_offset_m: f64| {
            let mut metrics = EpisodeMetrics::new(Task::TranslateY, &step_timing());
            for (k, y) in [0.0, 0.002, 0.004, 0.0049].into_iter().enumerate() {
                step(&mut metrics, 1.0 + 0.1 * k as f64, y, 0.005 + estimate_offset_m);
            }
            metrics.outcome()
        };
        let (a, b) = (outcome(0.0), outcome(0.001));
        assert_eq!(a, b);
        assert!((a.final_error_ratio - 0.02).abs() < 1e-9, "{}", a.final_error_ratio);
    }
}
