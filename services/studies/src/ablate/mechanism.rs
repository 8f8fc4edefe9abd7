//! Why the factorial's fingers collide, read from one run's log: how fast the outer contacts
//! (first and ring finger) slide along the cylinder's axis towards each other, how close the
//! fingertips come, and how far the outer fingers' force integrals are wound up against their
//! limit. The integrals are not in the log: its sensed states are replayed through the
//! controller, which answers them bit for bit as it did (checked, counted when not) and holds
//! them.

use crate::replay::configuration;
use inhand_controller_process::ControllerStage;
use inhand_frames::{FINGERS, Phase};
use inhand_model::hand::HandModel;
use inhand_recorder::read_log;
use inhand_runtime::run::{Fault, FaultPlan};
use nalgebra::Point3;
use serde::Serialize;
use std::path::Path;

/// The outer fingers (first, ring), whose planned forces point furthest off their normals.
const OUTER: [usize; 2] = [1, 3];
/// Fingertips count as having come together once they were apart this many cycles before.
const APART_CYCLES: usize = 10;
/// A trace keeps every this many cycles.
const SAMPLE_EVERY: usize = 10;
/// The window before the first finger–finger contact (or, without one, before the step) over
/// which the slide and the windup are taken.
pub const WINDOW_S: f64 = 0.1;

/// One run's traces, sampled every `SAMPLE_EVERY` cycles; times in seconds from the start.
#[derive(Debug, Clone, Default, Serialize)]
pub struct RunTrace {
    pub t_s: Vec<f64>,
    /// The smallest gap between adjacent fingertip spheres (first–middle, middle–ring), mm:
    /// 0 is touching.
    pub gap_mm: Vec<f64>,
    /// The outer contacts' distance apart along the object's axis, on the object (mm); NaN
    /// while either is not touching.
    pub outer_span_mm: Vec<f64>,
    /// The outer fingers' mean |∫Δf| as a share of the integral's limit.
    pub integral_share: Vec<f64>,
    pub release_s: Option<f64>,
    pub step_s: Option<f64>,
    /// The first time two fingertips came together after being apart.
    pub first_collision_s: Option<f64>,
    /// Whether every replayed command was the recorded one (else the integrals are not the run's).
    pub replay_exact: bool,
    /// How often a fingertip's contact ended during the grasp, all fingers together.
    pub grasp_contact_breaks: usize,
}

/// One run's mechanism in numbers.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct RunMechanism {
    /// When the fingers first touched each other, from the release and from the step (s,
    /// negative: before it).
    pub first_collision_after_release_s: Option<f64>,
    pub first_collision_after_step_s: Option<f64>,
    /// Each outer contact's mean speed along the object towards the other over the window
    /// (mm/s; negative: apart).
    pub inward_slide_mm_s: Option<f64>,
    /// The outer fingers' mean |∫Δf| / limit over the window.
    pub integral_share: Option<f64>,
    pub replay_exact: bool,
    pub grasp_contact_breaks: usize,
}

/// The traces of a logged run; None when the log cannot be read or replayed.
pub fn trace(log_path: &Path) -> Option<RunTrace> {
    let log = read_log(log_path).ok()?;
    let header = &log.header;
    let config = configuration(header, None).ok()?;
    let limit = config.controller.force_integral_bound_n_s();
    let mut stage =
        ControllerStage::for_episode(&config, header.episode.task, FaultPlan { fault: Fault::None, every: 1 });
    let hand = HandModel::shadow();
    let mut trace = RunTrace { replay_exact: true, ..RunTrace::default() };
    let mut apart_cycles = 0;
    let mut touching = [false; FINGERS];
    for (k, record) in log.records.iter().enumerate() {
        let truth = &record.truth;
        let t_s = truth.header.sim_time_ns as f64 * 1e-9;
        let phase = truth.header.phase();
        if phase == Some(Phase::Stabilise) {
            trace.release_s.get_or_insert(t_s);
        }
        if phase == Some(Phase::Manipulate) {
            trace.step_s.get_or_insert(t_s);
        }
        // The first time fingertips come together after being apart for `APART_CYCLES` (at the
        // smallest spread they touch from the start).
        if truth.finger_collisions != 0 && apart_cycles >= APART_CYCLES {
            trace.first_collision_s.get_or_insert(t_s);
        }
        apart_cycles = if truth.finger_collisions == 0 { apart_cycles + 1 } else { 0 };
        for (i, was) in touching.iter_mut().enumerate() {
            let now = truth.contacts[i].in_contact != 0;
            trace.grasp_contact_breaks += usize::from(phase == Some(Phase::Grasp) && *was && !now);
            *was = now;
        }
        if let (Some(recorded), Some((replayed, _))) = (&record.command, stage.answer(&record.sensed)) {
            trace.replay_exact &= crate::replay::same_command(recorded, &replayed);
        }
        if k % SAMPLE_EVERY != 0 {
            continue;
        }
        let integrals = stage.force_integrals_n_s()?;
        let centres: [Point3<f64>; FINGERS] =
            std::array::from_fn(|i| hand.chains[i].tip_centre(&record.state.joint_angles_rad));
        let gap = |i: usize, j: usize| {
            (centres[i] - centres[j]).norm() - hand.chains[i].tip_radius_m - hand.chains[j].tip_radius_m
        };
        let world_to_object = truth.object_pose_world.to_isometry().inverse();
        let axial = |i: usize| {
            let c = &truth.contacts[i];
            (c.in_contact != 0).then(|| (world_to_object * Point3::from(c.point_world_m)).z)
        };
        let span = match (axial(OUTER[0]), axial(OUTER[1])) {
            (Some(a), Some(b)) => (a - b).abs() * 1e3,
            _ => f64::NAN,
        };
        trace.t_s.push(t_s);
        trace.gap_mm.push(gap(1, 2).min(gap(2, 3)) * 1e3);
        trace.outer_span_mm.push(span);
        // Without an integral (a bound of 0) nothing winds up.
        let share = |i: usize| if limit > 0.0 { integrals[i].abs() / limit } else { 0.0 };
        trace.integral_share.push(OUTER.iter().map(|&i| share(i)).sum::<f64>() / 2.0);
    }
    Some(trace)
}

impl RunTrace {
    /// The numbers of the window before the first collision (or the step).
    pub fn mechanism(&self) -> RunMechanism {
        let since = |from: Option<f64>| Some(self.first_collision_s? - from?);
        let end = self.first_collision_s.or(self.step_s);
        let window: Vec<usize> = match end {
            Some(end) => (0..self.t_s.len()).filter(|&k| self.t_s[k] <= end && self.t_s[k] > end - WINDOW_S).collect(),
            None => Vec::new(),
        };
        // The span's change between the window's first and last sample with both touching.
        let touching: Vec<usize> = window.iter().copied().filter(|&k| self.outer_span_mm[k].is_finite()).collect();
        let inward_slide_mm_s = match (touching.first(), touching.last()) {
            (Some(&a), Some(&b)) if self.t_s[b] > self.t_s[a] => {
                Some((self.outer_span_mm[a] - self.outer_span_mm[b]) / 2.0 / (self.t_s[b] - self.t_s[a]))
            }
            _ => None,
        };
        let shares: Vec<f64> = window.iter().map(|&k| self.integral_share[k]).collect();
        RunMechanism {
            first_collision_after_release_s: since(self.release_s),
            first_collision_after_step_s: since(self.step_s),
            inward_slide_mm_s,
            integral_share: (!shares.is_empty()).then(|| shares.iter().sum::<f64>() / shares.len() as f64),
            replay_exact: self.replay_exact,
            grasp_contact_breaks: self.grasp_contact_breaks,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trace_of(span_mm: impl Fn(f64) -> f64) -> RunTrace {
        let t_s: Vec<f64> = (0..200).map(|k| k as f64 * 0.01).collect();
        RunTrace {
            outer_span_mm: t_s.iter().map(|&t| span_mm(t)).collect(),
            gap_mm: vec![1.0; t_s.len()],
            integral_share: t_s.iter().map(|&t| if t > 1.0 { 1.0 } else { 0.5 }).collect(),
            release_s: Some(0.6),
            step_s: Some(1.0),
            first_collision_s: Some(1.5),
            replay_exact: true,
            grasp_contact_breaks: 0,
            t_s,
        }
    }

    #[test]
    fn the_window_before_the_first_collision_gives_the_slide_and_the_windup() {
        // The outer contacts close at 4 mm/s together: each slides 2 mm/s towards the other.
        let mechanism = trace_of(|t| 44.0 - 4.0 * t).mechanism();
        assert!((mechanism.inward_slide_mm_s.unwrap() - 2.0).abs() < 1e-9, "{mechanism:?}");
        assert_eq!(mechanism.integral_share, Some(1.0));
        assert!((mechanism.first_collision_after_release_s.unwrap() - 0.9).abs() < 1e-9);
        assert!((mechanism.first_collision_after_step_s.unwrap() - 0.5).abs() < 1e-9);
        // A contact lost in the window's last samples: the slide up to it.
        let lost = trace_of(|t| if t > 1.45 { f64::NAN } else { 44.0 + 6.0 * t }).mechanism();
        assert!((lost.inward_slide_mm_s.unwrap() + 3.0).abs() < 1e-9, "{lost:?}");
    }

    #[test]
    fn without_a_collision_the_window_ends_at_the_step() {
        let mut trace = trace_of(|t| 44.0 - 4.0 * t);
        trace.first_collision_s = None;
        let mechanism = trace.mechanism();
        assert_eq!(mechanism.first_collision_after_release_s, None);
        // The window before the step, all in the integral's half share.
        assert_eq!(mechanism.integral_share, Some(0.5));
        assert!((mechanism.inward_slide_mm_s.unwrap() - 2.0).abs() < 1e-9);
    }
}
