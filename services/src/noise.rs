//! The tactile-noise injector: Gaussian noise on each contact location (σ_p per axis, metres)
//! and force magnitude (σ_f, newtons), seeded and reproducible. σ = 0 passes frames through
//! bit for bit. Forces stay non-negative (a tactile sensor reads pressure); the in-contact flag
//! and everything else are untouched.

use iceoryx2::prelude::Service;
use inhand_shared::episode::{Episode, Fault, RunArgs};
use inhand_shared::frames::{FrameHeader, Phase, SimState};
use inhand_shared::transport::{Component, RunNode, TransportError, monotonic_ns, topic};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};

/// Noise on sensed contacts.
pub struct NoiseInjector {
    rng: StdRng,
    position: Option<Normal<f64>>,
    force: Option<Normal<f64>>,
}

impl NoiseInjector {
    /// `None` for a σ that is zero; σ must be finite and ≥ 0 (checked by the episode arguments).
    pub fn new(pos_sigma_m: f64, force_sigma_n: f64, seed: u64) -> Self {
        let normal = |sigma: f64| (sigma > 0.0).then(|| Normal::new(0.0, sigma).expect("σ is finite and positive"));
        Self { rng: StdRng::seed_from_u64(seed), position: normal(pos_sigma_m), force: normal(force_sigma_n) }
    }

    /// The noisy copy of a sensed state.
    pub fn apply(&mut self, state: &SimState) -> SimState {
        let mut noisy = *state;
        for tip in noisy.fingertips.iter_mut().filter(|t| t.touching()) {
            if let Some(n) = &self.position {
                for v in &mut tip.location_palm_m {
                    *v += n.sample(&mut self.rng);
                }
            }
            if let Some(n) = &self.force {
                tip.force_n = (tip.force_n + n.sample(&mut self.rng)).max(0.0);
            }
        }
        noisy
    }
}

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NoiseError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error("inhand-noise: no state from {simulator} within {seconds} s: the simulator stopped answering")]
    SimulatorSilent { simulator: &'static str, seconds: f64 },
}

/// Forwards every state of a run with noise until the episode's last state.
pub fn run<S: Service>(episode: &Episode, run: &RunArgs) -> Result<u64, NoiseError> {
    let node = RunNode::<S>::for_run(run, Component::Noise)?;
    let wake = node.wake(Component::Noise)?;
    let states = node.inbox::<SimState>(topic::SIM_STATE)?;
    let sensed = node.outbox::<SimState>(topic::SENSED_STATE, &[Component::Controller, Component::Recorder])?;
    node.doorbell(Component::Simulator)?.ring()?;
    let mut injector = NoiseInjector::new(episode.pos_noise_m, episode.force_noise_n, episode.seed);
    let mut forwarded = 0;
    loop {
        // The first state may take the whole start-up; later ones come every cycle.
        let timeout = if forwarded == 0 { run.startup_timeout() } else { run.peer_timeout() };
        let done = wake.wait_until(timeout, || -> Result<Option<bool>, NoiseError> {
            let mut done = None;
            while let Some(state) = states.take()? {
                if state.header.run_tag != node.run_tag {
                    continue;
                }
                let received = monotonic_ns();
                let mut noisy = injector.apply(&state);
                noisy.header.recv_time_ns = received;
                let seq = state.header.seq;
                if run.inject(Fault::NanState, seq) {
                    noisy.fingertips[0].force_n = f64::NAN;
                }
                if run.inject(Fault::ForeignState, seq) {
                    let foreign = SimState { header: FrameHeader { run_tag: !node.run_tag, ..noisy.header }, ..noisy };
                    sensed.send_waking(foreign, &[Component::Controller])?;
                }
                noisy.header.send_time_ns = monotonic_ns();
                // The recorder reads it when the cycle's command wakes it (or the last state).
                let last = state.header.phase() == Some(Phase::Done);
                let wake = if last { &Component::ALL[..] } else { &[Component::Controller] };
                sensed.send_waking(noisy, wake)?;
                if run.inject(Fault::RepeatState, seq) {
                    sensed.send_waking(noisy, &[Component::Controller])?;
                }
                forwarded += 1;
                if state.header.phase() == Some(Phase::Done) {
                    done = Some(true);
                } else {
                    done.get_or_insert(false);
                }
            }
            Ok(done)
        })?;
        match done {
            Some(true) => return Ok(forwarded),
            Some(false) => {}
            None => {
                return Err(NoiseError::SimulatorSilent {
                    simulator: Component::Simulator.process_name(run.sim),
                    seconds: timeout.as_secs_f64(),
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    //! σ = 0 passes frames through unchanged; the same seed gives the same noise; the noise has
    //! the requested spread; forces never go negative.
    use super::*;
    use inhand_shared::frames::{FingertipContact, FrameHeader, Pose};

    fn state() -> SimState {
        let touching =
            FingertipContact { location_palm_m: [0.01, -0.04, 0.12], force_n: 0.2, in_contact: 1, _reserved: 0 };
        SimState {
            header: FrameHeader::ZERO,
            joint_angles_rad: [0.3; 17],
            fingertips: [touching, touching, FingertipContact::NONE, touching],
            object_pose_palm: Pose::IDENTITY,
        }
    }

    #[test]
    fn zero_sigma_passes_frames_through_unchanged() {
        let mut injector = NoiseInjector::new(0.0, 0.0, 3);
        assert_eq!(injector.apply(&state()), state());
    }

    #[test]
    fn the_same_seed_gives_the_same_noise_and_another_seed_other_noise() {
        let run = |seed| {
            let mut injector = NoiseInjector::new(0.005, 0.3, seed);
            (0..50).map(|_| injector.apply(&state())).collect::<Vec<_>>()
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }

    #[test]
    fn noise_has_the_requested_spread_and_spares_what_it_must() {
        let mut injector = NoiseInjector::new(0.005, 0.3, 11);
        let n = 20_000;
        let (mut sum, mut sum_sq) = (0.0, 0.0);
        for _ in 0..n {
            let noisy = injector.apply(&state());
            let dx = noisy.fingertips[0].location_palm_m[0] - 0.01;
            sum += dx;
            sum_sq += dx * dx;
            assert!(noisy.fingertips.iter().all(|t| t.force_n >= 0.0));
            assert_eq!(noisy.fingertips[2], FingertipContact::NONE, "no contact, no noise");
            assert_eq!(noisy.joint_angles_rad, state().joint_angles_rad);
            assert_eq!(noisy.object_pose_palm, state().object_pose_palm);
        }
        let mean = sum / n as f64;
        let sd = (sum_sq / n as f64 - mean * mean).sqrt();
        assert!(mean.abs() < 2e-4 && (sd - 0.005).abs() < 2e-4, "mean {mean}, σ {sd}");
    }
}
