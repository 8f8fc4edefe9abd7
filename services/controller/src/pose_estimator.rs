//! The object pose between and through the delay of pose samples: a camera's tracker gives the
//! pose late and seldom, the joint encoders give the fingertips every cycle. Under the paper's
//! fixed-contact assumption a held object moves as the fingertips that hold it, so the
//! estimator integrates that motion (the *odometry* `A`, in the palm frame: each cycle, the
//! rigid motion that best carries the touching fingertips' contact points from where they
//! were to where the kinematics puts them now, by Kabsch's method, composed onto the last).
//! The estimate is anchored at the last sample's time `t_a` with a filtered pose `P̂_a`: now
//! it is `A(now)·A(t_a)⁻¹·P̂_a`. A sample taken at `t_s` is compared with the estimate replayed
//! at `t_s` (`A(t_s)·A(t_a)⁻¹·P̂_a`, from the recorded odometry), the new anchor moves a share
//! `L = 1 − exp(−Δt/τ)` of the way from it to the sample, `Δt` the time since the previous
//! sample and τ `pose_filter_s` (the n-th sample at least 1/n, so that the first samples are
//! averaged whole): the late sample's information is carried to now by the
//! fingertips' motion since, and white tracker noise is averaged over τ.
//!
//! It reads no object shape, size or mass: only the fingertips' kinematics, the sensed
//! contact points and the tracker's pose.

use inhand_frames::FINGERS;
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use std::collections::VecDeque;

/// Odometry is kept this long, for samples this late (the config's latency bound).
const HISTORY_NS: u64 = 1_100_000_000;
/// A rigid fit that turns more than this in one cycle, or leaves a contact further than
/// `MAX_RESIDUAL_M` from where its fingertip carried it, is not a held object's motion.
const MAX_TURN_PER_CYCLE_RAD: f64 = 0.05;
const MAX_RESIDUAL_M: f64 = 0.002;

/// Per finger, its contact (palm frame) and its fingertip's link, when touching.
pub type HeldContacts = [Option<(Point3<f64>, Isometry3<f64>)>; FINGERS];

/// The last pose sample: its time, the odometry then, the sample as it came and the filtered
/// pose then (the estimate's anchor).
#[derive(Debug, Clone, Copy)]
struct Anchor {
    time_ns: u64,
    odometry: Isometry3<f64>,
    sample: Isometry3<f64>,
    filtered: Isometry3<f64>,
}

impl Anchor {
    /// `pose`, taken at the anchor's time, carried to the time of `odometry`.
    fn carry(&self, odometry: &Isometry3<f64>, pose: &Isometry3<f64>) -> Isometry3<f64> {
        odometry * self.odometry.inverse() * pose
    }
}

#[derive(Debug, Clone)]
pub struct PoseEstimator {
    /// The object's motion integrated from the fingertips, palm frame.
    odometry: Isometry3<f64>,
    /// (time, odometry) per cycle, oldest first.
    history: VecDeque<(u64, Isometry3<f64>)>,
    /// The last sample; `None` before the first valid one.
    anchor: Option<Anchor>,
    /// Valid samples taken so far.
    samples: u32,
    /// The contact points (palm frame) and fingertip links of the previous cycle.
    previous: HeldContacts,
}

impl Default for PoseEstimator {
    fn default() -> Self {
        Self {
            odometry: Isometry3::identity(),
            history: VecDeque::new(),
            anchor: None,
            samples: 0,
            previous: [None; FINGERS],
        }
    }
}

impl PoseEstimator {
    /// Carries the object with the fingertips for one cycle: `tips` lists the fingertip link
    /// (now) of each finger touching a released object. The fingers that touched last cycle
    /// too carry their contact points; fewer than three: the object is taken to stand still.
    pub fn predict(&mut self, time_ns: u64, tips: &[Option<Isometry3<f64>>; FINGERS]) {
        // Pairs of (contact then, contact carried by its fingertip to now).
        let mut pairs = [(Point3::origin(), Point3::origin()); FINGERS];
        let mut n = 0;
        for (i, tip) in tips.iter().enumerate() {
            if let (Some(tip), Some((p, tip_then))) = (tip, &self.previous[i]) {
                pairs[n] = (*p, tip * tip_then.inverse() * p);
                n += 1;
            }
        }
        if n >= 3
            && let Some(motion) = rigid_fit(&pairs[..n])
        {
            self.odometry = motion * self.odometry;
            // Products of unit quaternions drift off unit length over many cycles.
            self.odometry.rotation.renormalize_fast();
        }
        self.previous = [None; FINGERS];
        self.history.push_back((time_ns, self.odometry));
        while self.history.front().is_some_and(|(t, _)| time_ns.saturating_sub(*t) > HISTORY_NS) {
            self.history.pop_front();
        }
    }

    /// This cycle's contacts (palm frame) and fingertip links, which the next prediction
    /// carries along.
    pub fn hold(&mut self, contacts: HeldContacts) {
        self.previous = contacts;
    }

    /// Takes a valid pose sample taken at `sample_ns`; a sample already taken is ignored.
    pub fn correct(&mut self, sample_ns: u64, sample: &Isometry3<f64>, filter_s: f64) {
        if self.anchor.is_some_and(|a| sample_ns <= a.time_ns) {
            return;
        }
        let then = self.odometry_at(sample_ns);
        self.samples += 1;
        let filtered = match self.anchor {
            Some(last) if filter_s > 0.0 => {
                let replayed = last.carry(&then, &last.filtered);
                // The first samples are averaged whole (the n-th weighs 1/n) until the filter's
                // own share is the larger: the estimate then starts from their mean, not from
                // the first sample's noise.
                let fading = 1.0 - (-((sample_ns - last.time_ns) as f64 * 1e-9) / filter_s).exp();
                replayed.lerp_slerp(sample, fading.max(1.0 / self.samples as f64))
            }
            _ => *sample,
        };
        self.anchor = Some(Anchor { time_ns: sample_ns, odometry: then, sample: *sample, filtered });
    }

    /// The estimate now, or `None` before the first valid sample.
    pub fn estimate(&self) -> Option<Isometry3<f64>> {
        self.anchor.map(|a| a.carry(&self.odometry, &a.filtered))
    }

    /// The last sample carried to now by the fingertips' motion since it was taken, unfiltered:
    /// what slip is judged against (with samples of every cycle, the sensed pose itself).
    pub fn carried_sample(&self) -> Option<Isometry3<f64>> {
        self.anchor.map(|a| a.carry(&self.odometry, &a.sample))
    }

    /// `pose`, as it was at `time_ns`, carried to now by the fingertips' motion since.
    pub fn carry_to_now(&self, time_ns: u64, pose: &Isometry3<f64>) -> Isometry3<f64> {
        self.odometry * self.odometry_at(time_ns).inverse() * pose
    }

    /// The odometry recorded at `time_ns` (the nearest cycle at or before it).
    fn odometry_at(&self, time_ns: u64) -> Isometry3<f64> {
        self.history.iter().rev().find(|(t, _)| *t <= time_ns).or(self.history.front()).map_or(self.odometry, |h| h.1)
    }
}

/// The rigid motion carrying each pair's first point onto its second, least squares
/// (Kabsch); `None` when the points do not determine a rotation.
fn rigid_fit(pairs: &[(Point3<f64>, Point3<f64>)]) -> Option<Isometry3<f64>> {
    let n = pairs.len() as f64;
    let from_mean = pairs.iter().fold(Vector3::zeros(), |a, (p, _)| a + p.coords) / n;
    let to_mean = pairs.iter().fold(Vector3::zeros(), |a, (_, q)| a + q.coords) / n;
    let mut covariance = Matrix3::zeros();
    for (p, q) in pairs {
        covariance += (q.coords - to_mean) * (p.coords - from_mean).transpose();
    }
    let svd = covariance.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    if svd.singular_values[1] < 1e-12 * svd.singular_values[0].max(1e-30) {
        return None; // collinear points: a turn about their line is undetermined
    }
    let mut d = Matrix3::identity();
    d[(2, 2)] = (u * v_t).determinant().signum();
    // U·D·Vᵀ is orthonormal by construction: converted directly, not iterated.
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(u * d * v_t));
    let translation = to_mean - rotation * from_mean;
    let motion = Isometry3::from_parts(Translation3::from(translation), rotation);
    // Fingertips move millimetres per cycle at most: a larger fit is a bad one.
    let plausible = translation.iter().all(|v| v.is_finite())
        && rotation.coords.iter().all(|v| v.is_finite())
        && rotation.angle() < MAX_TURN_PER_CYCLE_RAD
        && pairs.iter().all(|(p, q)| (motion * p - q).norm() < MAX_RESIDUAL_M);
    plausible.then_some(motion)
}

#[cfg(test)]
mod tests {
    //! Under the fixed-contact assumption the estimate follows the object through the delay
    //! of its samples; noisy samples are averaged; collinear contacts fit nothing.
    use super::*;

    /// An object translating and turning; four contact points fixed on it and fingertip links
    /// that carry them.
    fn object_at(t: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(0.0, 0.005 * (t * 2.0).sin(), 0.1 + 0.002 * t),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.2 * (t * 1.5).sin()),
        )
    }

    const ON_OBJECT: [[f64; 3]; 4] = [[0.0, 0.015, 0.0], [0.0, -0.015, 0.02], [0.0, -0.015, 0.0], [0.0, -0.015, -0.02]];

    /// The contacts on the object at `t` and fingertip links that move rigidly with it (no
    /// rolling, no sliding).
    fn held(t: f64) -> HeldContacts {
        let object = object_at(t);
        let tip = object * Isometry3::translation(0.01, 0.0, 0.0);
        std::array::from_fn(|i| Some((object * Point3::from(ON_OBJECT[i]), tip)))
    }

    fn tips(t: f64) -> [Option<Isometry3<f64>>; FINGERS] {
        held(t).map(|h| h.map(|(_, tip)| tip))
    }

    #[test]
    fn the_estimate_follows_the_object_through_a_40_ms_delay_of_30_hz_samples() {
        let mut estimator = PoseEstimator::default();
        let mut worst: f64 = 0.0;
        for k in 0..3000u64 {
            let t = k as f64 * 1e-3;
            estimator.predict(k * 1_000_000, &tips(t));
            // The tracker: a sample every 33.3 ms, each arriving 40 ms late.
            if k >= 40 {
                let taken = ((k - 40) as f64 / 33.333).floor() * 33.333;
                let taken = taken.ceil() as u64;
                estimator.correct(taken * 1_000_000, &object_at(taken as f64 * 1e-3), 0.0);
            }
            // Contact points as this cycle's estimate places them: the true ones here.
            estimator.hold(held(t));
            if k >= 100 {
                let estimate = estimator.estimate().expect("sampled");
                let error = (estimate.translation.vector - object_at(t).translation.vector).norm();
                let angle = (estimate.rotation.inverse() * object_at(t).rotation).angle();
                worst = worst.max(error).max(angle * 0.01);
            }
        }
        // Bound: exact but for rounding, where the tracker's pose is 40–73 ms old.
        assert!(worst < 1e-9, "worst error {worst} m");
    }

    #[test]
    fn without_the_fingertips_the_estimate_is_the_last_sample() {
        let mut estimator = PoseEstimator::default();
        estimator.predict(0, &[None; FINGERS]);
        assert!(estimator.estimate().is_none());
        let sample = object_at(0.3);
        estimator.correct(0, &sample, 0.05);
        estimator.predict(1_000_000, &[None; FINGERS]);
        assert!((estimator.estimate().unwrap().translation.vector - sample.translation.vector).norm() < 1e-15);
    }

    #[test]
    fn the_filter_averages_white_tracker_noise() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let noise = Normal::new(0.0, 0.001).unwrap();
        let mut estimator = PoseEstimator::default();
        let mut errors = Vec::new();
        let still = Isometry3::translation(0.0, 0.0, 0.1);
        for k in 0..30_000u64 {
            estimator.predict(k * 1_000_000, &[None; FINGERS]);
            if k % 33 == 0 {
                let noisy = Translation3::new(noise.sample(&mut rng), noise.sample(&mut rng), 0.0) * still;
                estimator.correct(k * 1_000_000, &noisy, 0.1);
            }
            if k > 1000 {
                errors.push(estimator.estimate().unwrap().translation.vector.x - still.translation.vector.x);
            }
        }
        let sigma = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
        // L = 1 − exp(−0.033/0.1) = 0.28: σ·√(L/(2 − L)) = 0.4 mm.
        assert!(sigma < 0.5e-3, "σ {sigma}");
    }

    #[test]
    fn the_first_samples_are_averaged_whole() {
        // With a filter far longer than the samples' spacing, the estimate of a still object
        // is their mean, not the first sample weighed down by the filter.
        let mut estimator = PoseEstimator::default();
        let offsets = [0.002, -0.001, 0.0005, 0.0015, -0.002, 0.001];
        for (k, x) in offsets.iter().enumerate() {
            let t = k as u64 * 33_000_000;
            estimator.predict(t, &[None; FINGERS]);
            estimator.correct(t, &Isometry3::translation(*x, 0.0, 0.1), 5.0);
        }
        let mean = offsets.iter().sum::<f64>() / offsets.len() as f64;
        assert!((estimator.estimate().unwrap().translation.vector.x - mean).abs() < 1e-12);
    }

    #[test]
    fn collinear_points_fit_no_rotation() {
        let line: Vec<_> = (0..3).map(|k| (Point3::new(k as f64, 0.0, 0.0), Point3::new(k as f64, 0.0, 0.0))).collect();
        assert!(rigid_fit(&line).is_none());
    }
}
