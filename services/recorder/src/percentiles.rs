//! Latency distributions as the benchmarks and the real-time summary report them.

use serde::{Deserialize, Serialize};

/// p50, p90, p99 and max of a set of durations, in microseconds, and how many there were.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Percentiles {
    pub p50_us: f64,
    pub p90_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
    pub n: usize,
}

impl Percentiles {
    /// Nearest-rank percentiles of `samples_ns` (sorted in place); all zero when empty.
    pub fn of_ns(samples_ns: &mut [u64]) -> Self {
        samples_ns.sort_unstable();
        let n = samples_ns.len();
        let rank = |p: f64| -> f64 {
            if n == 0 {
                return 0.0;
            }
            let k = ((p * n as f64).ceil() as usize).clamp(1, n) - 1;
            samples_ns[k] as f64 / 1000.0
        };
        Self { p50_us: rank(0.50), p90_us: rank(0.90), p99_us: rank(0.99), max_us: rank(1.0), n }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles_of_one_to_a_hundred() {
        let mut samples: Vec<u64> = (1..=100).rev().map(|k| k * 1000).collect();
        let p = Percentiles::of_ns(&mut samples);
        assert_eq!((p.p50_us, p.p90_us, p.p99_us, p.max_us, p.n), (50.0, 90.0, 99.0, 100.0, 100));
        assert_eq!(Percentiles::of_ns(&mut []).n, 0);
    }
}
