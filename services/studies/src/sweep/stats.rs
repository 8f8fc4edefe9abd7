//! Per-level statistics of a sweep. Every success rate is given two ways, each with its 95 %
//! Wilson interval: as the paper counts it, successes / (runs − grasp failures), since a
//! failed grasp never reaches the manipulation the experiment is about; and over all runs.

use inhand_launcher::batch::EpisodeResult;
use inhand_recorder::Failure;
use serde::{Deserialize, Serialize};

/// Failure counts by class (every class present, zeros included).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FailureCounts {
    pub grasp: usize,
    pub finger_collision: usize,
    pub surface_change: usize,
    pub object_lost: usize,
    pub timeout: usize,
    pub component_died: usize,
}

impl FailureCounts {
    pub fn add(&mut self, failure: Failure) {
        *match failure {
            Failure::Grasp => &mut self.grasp,
            Failure::FingerCollision => &mut self.finger_collision,
            Failure::SurfaceChange => &mut self.surface_change,
            Failure::ObjectLost => &mut self.object_lost,
            Failure::Timeout => &mut self.timeout,
            Failure::ComponentDied => &mut self.component_died,
        } += 1;
    }

    /// The counts of several levels together.
    pub fn over<'a>(levels: impl IntoIterator<Item = &'a LevelStats>) -> Self {
        let mut total = Self::default();
        levels.into_iter().for_each(|l| total.merge(&l.failures));
        total
    }

    pub fn merge(&mut self, other: &Self) {
        self.grasp += other.grasp;
        self.finger_collision += other.finger_collision;
        self.surface_change += other.surface_change;
        self.object_lost += other.object_lost;
        self.timeout += other.timeout;
        self.component_died += other.component_died;
    }

    pub fn total(&self) -> usize {
        self.grasp + self.finger_collision + self.surface_change + self.object_lost + self.timeout + self.component_died
    }

    /// (class name, count) in the failure classes' order.
    pub fn by_class(&self) -> [(&'static str, usize); 6] {
        [
            ("grasp", self.grasp),
            ("finger_collision", self.finger_collision),
            ("surface_change", self.surface_change),
            ("object_lost", self.object_lost),
            ("timeout", self.timeout),
            ("component_died", self.component_died),
        ]
    }
}

pub use crate::rate::Rate;

/// One noise level of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LevelStats {
    pub pos_noise_m: f64,
    pub force_noise: f64,
    pub runs: usize,
    pub seeds: Vec<u64>,
    pub successes: usize,
    /// successes / (runs − grasp failures); `null` when every grasp failed.
    pub success_rate: Option<f64>,
    /// The same (the paper's rate) with its interval.
    pub paper_rate: Rate,
    /// successes / runs, with its interval.
    pub rate_all_runs: Rate,
    /// Episodes in which a fingertip lost its contact for good (the object may still be held).
    #[serde(default)]
    pub episodes_with_contacts_lost: usize,
    pub failures: FailureCounts,
    /// Runs that failed without a failure class: they ended with a final error above 0.2.
    pub inaccurate: usize,
    /// Mean and sample variance of the final error ratio over the runs past the grasp
    /// (failed ones included), `null` with fewer than one (two) such runs.
    pub final_error_mean: Option<f64>,
    pub final_error_var: Option<f64>,
    /// The mean final error of the runs that ended without a failure class (the object held,
    /// the error above the bound or not), and how many they were.
    #[serde(default)]
    pub held: usize,
    #[serde(default)]
    pub held_final_error_mean: Option<f64>,
    /// The swept value in the plots' unit, and the `[sensing]` keys the level set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub swept: Option<f64>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sensing: Vec<(String, f64)>,
}

impl LevelStats {
    pub fn new(pos_noise_m: f64, force_noise: f64, seeds: &[u64], results: &[EpisodeResult]) -> Self {
        let mut failures = FailureCounts::default();
        for failure in results.iter().filter_map(EpisodeResult::failure) {
            failures.add(failure);
        }
        let successes = results.iter().filter(|r| r.success()).count();
        let errors: Vec<f64> = results.iter().filter_map(EpisodeResult::final_error).collect();
        let (mean, var) = mean_and_variance(&errors);
        let held: Vec<f64> = results
            .iter()
            .filter_map(EpisodeResult::summary)
            .filter(|s| s.outcome.failure.is_none())
            .map(|s| s.outcome.final_error_ratio)
            .collect();
        let contacts_lost = results.iter().filter(|r| r.summary().is_some_and(|s| s.outcome.contacts_lost > 0)).count();
        Self {
            pos_noise_m,
            force_noise,
            runs: results.len(),
            seeds: seeds.to_vec(),
            successes,
            success_rate: rate(successes, results.len() - failures.grasp),
            paper_rate: crate::paper::rate(successes, results.len(), failures.grasp),
            rate_all_runs: Rate::new(successes, results.len()),
            episodes_with_contacts_lost: contacts_lost,
            inaccurate: results.len() - successes - failures.total(),
            failures,
            final_error_mean: mean,
            final_error_var: var,
            held: held.len(),
            held_final_error_mean: mean_and_variance(&held).0,
            swept: None,
            sensing: Vec::new(),
        }
    }
}

fn rate(successes: usize, counted: usize) -> Option<f64> {
    crate::rate::ratio(successes, counted)
}

/// The median (the mean of the middle two for an even count); None for no values.
pub fn median(mut values: Vec<f64>) -> Option<f64> {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    (n > 0).then(|| if n % 2 == 1 { values[n / 2] } else { 0.5 * (values[n / 2 - 1] + values[n / 2]) })
}

/// Mean and sample variance (n − 1).
pub fn mean_and_variance(values: &[f64]) -> (Option<f64>, Option<f64>) {
    let n = values.len();
    if n == 0 {
        return (None, None);
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let var = (n > 1).then(|| values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64);
    (Some(mean), var)
}

/// The paper's rate and the rate over all runs, pooled over several levels (or sweeps).
pub fn overall_rates<'a>(levels: impl IntoIterator<Item = &'a LevelStats>) -> (Rate, Rate) {
    let (successes, past_grasp, runs) = levels.into_iter().fold((0, 0, 0), |(s, c, n), level| {
        (s + level.successes, c + level.runs - level.failures.grasp, n + level.runs)
    });
    (crate::paper::rate(successes, runs, runs - past_grasp), Rate::new(successes, runs))
}

#[cfg(test)]
mod tests {
    use super::*;
    use inhand_recorder::Outcome;
    use inhand_recorder::Summary;

    fn finished(failure: Option<Failure>, final_error_ratio: f64) -> EpisodeResult {
        EpisodeResult::Finished(Box::new(Summary {
            sim: "rapier".into(),
            controller: "inhand".into(),
            object: "cylinder".into(),
            motion: "translate-y".into(),
            pos_noise_m: 0.005,
            force_noise: 0.0,
            seed: 1,
            preset: "paper".into(),
            config_file: None,
            reference: "step".into(),
            sensor: None,
            sensing: Default::default(),
            gravity: "axis".into(),
            gravity_m_s2: [0.0, 0.0, -9.81],
            options: Default::default(),
            provenance: Default::default(),
            joint_margins: Default::default(),
            outcome: Outcome {
                success: failure.is_none() && final_error_ratio <= 0.2,
                failure,
                final_error_ratio,
                max_tracking_error_ratio: final_error_ratio,
                rms_tracking_error_ratio: final_error_ratio,
                cycles: 3000,
                sim_time_s: 3.0,
                orientation_drift_rad: Some(0.0),
                max_orientation_drift_rad: Some(0.0),
                translation_drift_m: None,
                max_translation_drift_m: None,
                contacts_lost: 0,
                max_grip_n: 1.0,
                hold_sag_m: None,
            },
            wall_s: 1.0,
            realtime: None,
            rejected: Default::default(),
        }))
    }

    #[test]
    fn grasp_failures_leave_the_denominator_and_the_error_statistics() {
        let results = [
            finished(None, 0.1),
            finished(None, 0.3),
            finished(Some(Failure::Grasp), f64::NAN),
            finished(Some(Failure::FingerCollision), 0.5),
            EpisodeResult::Failed { failure: Failure::ComponentDied, message: "killed".into() },
        ];
        let level = LevelStats::new(0.005, 0.0, &[1, 2, 3, 4, 5], &results);
        assert_eq!(level.successes, 1);
        assert_eq!(level.success_rate, Some(0.25));
        assert_eq!(level.failures.grasp, 1);
        assert_eq!(level.failures.finger_collision, 1);
        assert_eq!(level.failures.component_died, 1);
        assert_eq!(level.inaccurate, 1);
        let mean = level.final_error_mean.unwrap();
        assert!((mean - 0.3).abs() < 1e-12, "{mean}");
        let var = level.final_error_var.unwrap();
        assert!((var - 0.04).abs() < 1e-12, "{var}");
    }

    #[test]
    fn a_level_of_grasp_failures_has_no_rate_and_the_overall_rate_pools_runs() {
        let all_grasp = LevelStats::new(0.01, 0.0, &[1], &[finished(Some(Failure::Grasp), f64::NAN)]);
        assert_eq!(all_grasp.success_rate, None);
        assert_eq!(all_grasp.final_error_mean, None);
        let good = LevelStats::new(0.001, 0.0, &[2, 3], &[finished(None, 0.1), finished(None, 0.1)]);
        let one_bad =
            LevelStats::new(0.002, 0.0, &[4, 5], &[finished(None, 0.1), finished(Some(Failure::ObjectLost), 9.0)]);
        let (paper, all) = overall_rates([&all_grasp, &good, &one_bad]);
        assert_eq!(paper.rate, Some(0.75));
        assert_eq!((paper.successes, paper.runs, all.runs), (3, 4, 5));
        assert_eq!(all.rate, Some(0.6));
        assert_eq!(level_rates(&all_grasp), (None, Some(0.0)));
    }

    fn level_rates(level: &LevelStats) -> (Option<f64>, Option<f64>) {
        (level.paper_rate.rate, level.rate_all_runs.rate)
    }

    #[test]
    fn wilson_intervals_match_published_values_and_stay_in_zero_to_one() {
        // Wilson (1927) / Newcombe (1998), 95 %: 81/263 → 0.2553 … 0.3662; 0/10 → 0 … 0.2775;
        // 10/10 → 0.7225 … 1.
        let close = |r: Rate, lo: f64, hi: f64| {
            let [a, b] = r.ci95.unwrap();
            assert!((a - lo).abs() < 5e-4 && (b - hi).abs() < 5e-4, "{a} {b} vs {lo} {hi}");
        };
        close(Rate::new(81, 263), 0.2553, 0.3662);
        close(Rate::new(0, 10), 0.0, 0.2775);
        close(Rate::new(10, 10), 0.7225, 1.0);
        assert_eq!(Rate::new(0, 0).ci95, None);
        assert_eq!(Rate::new(158, 181).display(), "0.873 [0.82, 0.91] (158/181)");
    }
}
