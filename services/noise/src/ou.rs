//! Noise that is white or correlated in time: an Ornstein–Uhlenbeck process sampled every
//! cycle, `x' = a·x + σ·√(1 − a²)·ξ` with `a = exp(−dt/τ)`, whose stationary spread is σ and
//! whose autocorrelation falls as `exp(−lag/τ)`. τ = 0 is white noise, `x = σ·ξ`, drawn exactly
//! as before the correlated model existed (same draws, same order).

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

#[derive(Debug, Clone)]
pub struct Noise {
    sigma: f64,
    /// `a`; 0 for white noise.
    decay: f64,
    /// `σ·√(1 − a²)`.
    drive: f64,
    value: Option<f64>,
}

impl Noise {
    pub fn new(sigma: f64, correlation_time_s: f64, dt_s: f64) -> Self {
        let decay = if correlation_time_s > 0.0 { (-dt_s / correlation_time_s).exp() } else { 0.0 };
        Self { sigma, decay, drive: sigma * (1.0 - decay * decay).sqrt(), value: None }
    }

    pub fn is_off(&self) -> bool {
        self.sigma == 0.0
    }

    /// This cycle's value (the first one drawn from the stationary distribution).
    pub fn next(&mut self, rng: &mut impl Rng) -> f64 {
        let xi: f64 = StandardNormal.sample(rng);
        let value = match self.value {
            Some(previous) if self.decay > 0.0 => self.decay * previous + self.drive * xi,
            _ => self.sigma * xi,
        };
        self.value = Some(value);
        value
    }

    /// Forget the past (a contact that ends and starts again starts afresh).
    pub fn reset(&mut self) {
        self.value = None;
    }
}

#[cfg(test)]
mod tests {
    //! The samples' spread is σ and their lag-k autocorrelation exp(−k·dt/τ); τ = 0 is white.
    use super::*;
    use rand::SeedableRng;

    fn samples(sigma: f64, tau: f64, n: usize) -> Vec<f64> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let mut noise = Noise::new(sigma, tau, 0.001);
        (0..n).map(|_| noise.next(&mut rng)).collect()
    }

    fn autocorrelation(x: &[f64], lag: usize) -> f64 {
        let mean = x.iter().sum::<f64>() / x.len() as f64;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64;
        let cov = x.windows(lag + 1).map(|w| (w[0] - mean) * (w[lag] - mean)).sum::<f64>() / (x.len() - lag) as f64;
        cov / var
    }

    #[test]
    fn correlated_noise_has_its_sigma_and_correlation_time() {
        let tau = 0.02;
        let x = samples(0.3, tau, 400_000);
        let sd = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
        assert!((sd / 0.3 - 1.0).abs() < 0.05, "σ {sd}");
        for lag in [5, 20, 40] {
            let expected = (-(lag as f64) * 0.001 / tau).exp();
            let got = autocorrelation(&x, lag);
            assert!((got - expected).abs() < 0.03, "lag {lag}: {got} vs {expected}");
        }
        // The correlation time read back from the samples: where the autocorrelation is 1/e.
        let measured = (1..200).find(|&k| autocorrelation(&x, k) < (-1.0f64).exp()).unwrap() as f64 * 0.001;
        assert!((measured / tau - 1.0).abs() < 0.1, "τ measured {measured} s");
    }

    #[test]
    fn zero_correlation_time_is_white() {
        let x = samples(1.0, 0.0, 100_000);
        assert!(autocorrelation(&x, 1).abs() < 0.01);
        assert!(samples(0.0, 0.05, 10).iter().all(|v| *v == 0.0));
    }
}
