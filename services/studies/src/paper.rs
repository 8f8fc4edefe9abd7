//! The paper's figures (§4) that inhand's studies are set beside, and its rate formula, in
//! one place.

use crate::rate::Rate;

/// The paper's bound on the tracking error, as a share of the motion's scale.
pub const MAX_TRACKING_ERROR: f64 = 0.2;
/// The paper's Exp1/Exp2 success rate over its 200 runs …
pub const SUCCESS_RATE: f64 = 0.873;
/// … of which these failed: grasp failures, finger collisions, surface changes.
pub const GRASP_FAILURES: usize = 19;
pub const FINGER_COLLISIONS: usize = 22;
pub const SURFACE_CHANGES: usize = 1;
/// The paper's noise for Fig. 7–9 (and inhand's noisy benchmarks): σ_p = 0.5 cm, σ_f = 0.3 N.
pub const NOISE: (f64, f64) = (0.005, 0.3);
/// The paper's runs of Exp1 and Exp2 together.
pub const RUNS: usize = 200;

/// The paper's rate formula: successes over the runs whose grasp held (a grasp failure is the
/// simulation's set-up failing, not the controller's manipulation).
pub fn rate(successes: usize, runs: usize, grasp_failures: usize) -> Rate {
    Rate::new(successes, runs - grasp_failures)
}

/// The paper's own rate, from its counts, with its interval.
pub fn paper_rate() -> Rate {
    let successes = RUNS - GRASP_FAILURES - FINGER_COLLISIONS - SURFACE_CHANGES;
    let rate = rate(successes, RUNS, GRASP_FAILURES);
    debug_assert!((rate.rate.unwrap_or(0.0) - SUCCESS_RATE).abs() < 5e-4);
    rate
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_papers_counts_give_its_rate() {
        let rate = super::paper_rate();
        assert!((rate.rate.expect("runs") - super::SUCCESS_RATE).abs() < 5e-4);
    }
}
