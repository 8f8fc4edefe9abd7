//! A success rate with its 95 % interval: how every study reports one.

use serde::{Deserialize, Serialize};

/// A success rate with its 95 % Wilson score interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rate {
    pub successes: usize,
    /// The runs the rate is over.
    pub runs: usize,
    /// `null` without runs.
    pub rate: Option<f64>,
    pub ci95: Option<[f64; 2]>,
}

/// z of a two-sided 95 % interval.
const Z95: f64 = 1.959_963_984_540_054;

impl Rate {
    pub fn new(successes: usize, runs: usize) -> Self {
        let interval = (runs > 0).then(|| {
            let (n, p) = (runs as f64, successes as f64 / runs as f64);
            let z2 = Z95 * Z95;
            let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
            let half = Z95 / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
            [(centre - half).max(0.0), (centre + half).min(1.0)]
        });
        Self { successes, runs, rate: ratio(successes, runs), ci95: interval }
    }

    /// `0.873 [0.81, 0.92] (158/181)`, or `-`.
    pub fn display(&self) -> String {
        match (self.rate, self.ci95) {
            (Some(r), Some([lo, hi])) => format!("{r:.3} [{lo:.2}, {hi:.2}] ({}/{})", self.successes, self.runs),
            _ => "-".into(),
        }
    }
}

/// `successes / counted`; `None` when nothing counted.
pub fn ratio(successes: usize, counted: usize) -> Option<f64> {
    (counted > 0).then(|| successes as f64 / counted as f64)
}
