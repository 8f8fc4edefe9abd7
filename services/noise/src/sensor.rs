//! The tactile sensors and the pose estimate as the controller receives them: from the
//! simulator's perfect contacts, each fingertip's reading goes through the tactel grid, its
//! per-episode bias, its (white or correlated) noise and the force's resolution, then the
//! sensor's own contact detection and dropouts; the object pose gets the estimate's noise; and
//! both arrive `latency_cycles` late. Every model is off at its zero, and with all of them off
//! a state passes through bit for bit.

use crate::detection::Detector;
use crate::latency::Delay;
use crate::ou::Noise;
use crate::tactels::{TactelGrid, sense_in_palm};
use inhand_shared::config::SensingConfig;
use inhand_shared::frames::{FINGERS, FingertipContact, Pose, SimState};
use inhand_shared::hand::HandModel;
use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

/// One fingertip's sensor state.
#[derive(Debug, Clone)]
struct Fingertip {
    location_noise: [Noise; 3],
    force_noise: Noise,
    location_bias_m: Vector3<f64>,
    force_gain: f64,
    force_offset_n: f64,
    detector: Detector,
    dropout_left: u32,
}

/// The whole sensing model of one episode.
pub struct SensorModel {
    config: SensingConfig,
    rng: StdRng,
    tips: [Fingertip; FINGERS],
    pose_noise: [Noise; 6],
    grid: Option<(HandModel, TactelGrid)>,
    delay: Delay<([FingertipContact; FINGERS], Pose)>,
}

impl SensorModel {
    /// `config` with its white-noise σ already the episode's; `dt_s` the control period.
    pub fn new(config: &SensingConfig, seed: u64, dt_s: f64) -> Self {
        let mut rng = StdRng::seed_from_u64(seed);
        let tau = config.correlation_time_s;
        let noise = |sigma: f64| Noise::new(sigma, tau, dt_s);
        // Biases are drawn first, only when asked for, so that other models keep their draws.
        let mut draw =
            |sigma: f64| if sigma > 0.0 { Normal::new(0.0, sigma).expect("σ > 0").sample(&mut rng) } else { 0.0 };
        let tips = std::array::from_fn(|_| Fingertip {
            location_noise: std::array::from_fn(|_| noise(config.position_sigma_m)),
            force_noise: noise(config.force_sigma_n),
            location_bias_m: Vector3::new(
                draw(config.bias_location_m),
                draw(config.bias_location_m),
                draw(config.bias_location_m),
            ),
            force_gain: 1.0 + draw(config.bias_force_gain),
            force_offset_n: draw(config.bias_force_offset_n),
            detector: Detector::default(),
            dropout_left: 0,
        });
        let pose_noise = std::array::from_fn(|k| {
            noise(if k < 3 { config.pose_position_sigma_m } else { config.pose_orientation_sigma_rad })
        });
        let grid = (config.tactel_pitch_m > 0.0).then(|| {
            let hand = HandModel::shadow();
            let radius = hand.chains[0].tip_radius_m;
            (hand, TactelGrid::new(radius, config.tactel_pitch_m))
        });
        Self { config: config.clone(), rng, tips, pose_noise, grid, delay: Delay::new(config.latency_cycles as usize) }
    }

    /// The state as the sensors deliver it.
    pub fn apply(&mut self, state: &SimState) -> SimState {
        let mut sensed = *state;
        let c = &self.config;
        for (i, reading) in sensed.fingertips.iter_mut().enumerate() {
            let tip = &mut self.tips[i];
            if reading.touching() {
                let mut location = Point3::from(reading.location_palm_m);
                if let Some((hand, grid)) = &self.grid {
                    let chain = &hand.chains[i];
                    let link = chain.forward(&state.joint_angles_rad).tip();
                    let centre = link * chain.tip_centre;
                    location = sense_in_palm(grid, &location, &centre, &link.rotation, c.contact_patch_m);
                }
                location += tip.location_bias_m;
                for (axis, noise) in tip.location_noise.iter_mut().enumerate() {
                    if !noise.is_off() {
                        location[axis] += noise.next(&mut self.rng);
                    }
                }
                let mut force = reading.force_n * tip.force_gain + tip.force_offset_n;
                if !tip.force_noise.is_off() {
                    force += tip.force_noise.next(&mut self.rng);
                }
                // A tactile sensor reads pressure: never below zero.
                force = force.max(0.0);
                if c.force_resolution_n > 0.0 {
                    force = (force / c.force_resolution_n).round() * c.force_resolution_n;
                }
                reading.location_palm_m = location.coords.into();
                reading.force_n = force;
            } else {
                // A contact that ends takes its correlated noise with it.
                tip.location_noise.iter_mut().for_each(Noise::reset);
                tip.force_noise.reset();
            }
            if c.contact_threshold_n > 0.0 {
                let force = if reading.touching() { reading.force_n } else { 0.0 };
                reading.in_contact =
                    u32::from(tip.detector.update(force, c.contact_threshold_n, c.contact_hysteresis_n));
                if !reading.touching() {
                    *reading = FingertipContact::NONE;
                }
            }
            if c.dropout_probability > 0.0 {
                if tip.dropout_left == 0 && self.rng.random::<f64>() < c.dropout_probability {
                    tip.dropout_left = c.dropout_cycles;
                }
                if tip.dropout_left > 0 {
                    tip.dropout_left -= 1;
                    *reading = FingertipContact::NONE;
                }
            }
        }
        if self.pose_noise.iter().any(|n| !n.is_off()) {
            let mut draws = [0.0; 6];
            for (k, noise) in self.pose_noise.iter_mut().enumerate() {
                if !noise.is_off() {
                    draws[k] = noise.next(&mut self.rng);
                }
            }
            let pose = sensed.object_pose_palm.to_isometry();
            let shift = Translation3::new(draws[0], draws[1], draws[2]);
            let turn = UnitQuaternion::from_scaled_axis(Vector3::new(draws[3], draws[4], draws[5]));
            let noisy = nalgebra::Isometry3::from_parts(shift * pose.translation, turn * pose.rotation);
            sensed.object_pose_palm = Pose::from_isometry(&noisy);
        }
        let (fingertips, pose) = self.delay.push((sensed.fingertips, sensed.object_pose_palm));
        sensed.fingertips = fingertips;
        sensed.object_pose_palm = pose;
        sensed
    }
}

#[cfg(test)]
mod tests {
    //! Each model measured from its samples: the dropout rate and its bursts, the latency to
    //! the cycle, the biases fixed per episode, the detection threshold, every model's seeded
    //! reproducibility, and the bit-exact pass-through with everything off.
    use super::*;
    use inhand_shared::config::SensorPreset;
    use inhand_shared::frames::FrameHeader;

    fn state(k: u64) -> SimState {
        let touching =
            |f: f64| FingertipContact { location_palm_m: [0.01, -0.04, 0.12], force_n: f, in_contact: 1, _reserved: 0 };
        SimState {
            header: FrameHeader { seq: k, ..FrameHeader::ZERO },
            joint_angles_rad: [0.3; 17],
            fingertips: [touching(1.0), touching(0.5 + k as f64 * 1e-3), touching(0.04), FingertipContact::NONE],
            object_pose_palm: Pose::IDENTITY,
        }
    }

    fn run(config: &SensingConfig, seed: u64, n: u64) -> Vec<SimState> {
        let mut model = SensorModel::new(config, seed, 0.001);
        (0..n).map(|k| model.apply(&state(k))).collect()
    }

    #[test]
    fn with_every_model_off_states_pass_through_bit_for_bit() {
        let out = run(&SensingConfig::default(), 1, 50);
        for (k, s) in out.iter().enumerate() {
            assert_eq!(*s, state(k as u64));
        }
    }

    #[test]
    fn dropouts_come_at_their_rate_and_last_their_cycles() {
        let config = SensingConfig { dropout_probability: 0.02, dropout_cycles: 5, ..SensingConfig::default() };
        let out = run(&config, 4, 200_000);
        let missing: Vec<bool> = out.iter().map(|s| !s.fingertips[0].touching()).collect();
        let starts = missing.windows(2).filter(|w| !w[0] && w[1]).count();
        let runs: Vec<usize> = missing.split(|m| !m).map(<[bool]>::len).filter(|n| *n > 0).collect();
        // A burst starts with probability p in each cycle the reading is there.
        let there = missing.iter().filter(|m| !**m).count();
        let rate = starts as f64 / there as f64;
        assert!((rate / 0.02 - 1.0).abs() < 0.05, "burst rate {rate}");
        assert!(runs.iter().all(|n| n % 5 == 0), "bursts last 5 cycles (or back-to-back multiples)");
    }

    #[test]
    fn readings_arrive_exactly_their_latency_late() {
        let config = SensingConfig { latency_cycles: 7, ..SensingConfig::default() };
        let out = run(&config, 1, 40);
        for k in 7..40 {
            assert_eq!(out[k].fingertips, state(k as u64 - 7).fingertips, "cycle {k}");
            assert_eq!(out[k].header, state(k as u64).header, "the header stays the cycle's own");
            assert_eq!(out[k].joint_angles_rad, state(k as u64).joint_angles_rad);
        }
    }

    #[test]
    fn biases_are_fixed_for_an_episode_and_differ_between_fingertips() {
        let config = SensingConfig { bias_location_m: 0.002, bias_force_gain: 0.1, ..SensingConfig::default() };
        let out = run(&config, 9, 20);
        let offset = |s: &SimState, i: usize| s.fingertips[i].location_palm_m[0] - 0.01;
        assert!(out.iter().all(|s| (offset(s, 0) - offset(&out[0], 0)).abs() < 1e-15));
        assert!((offset(&out[0], 0) - offset(&out[0], 1)).abs() > 1e-6);
        assert!(out.iter().all(|s| (s.fingertips[0].force_n - out[0].fingertips[0].force_n).abs() < 1e-15));
    }

    #[test]
    fn a_contact_below_the_threshold_is_not_reported() {
        let config =
            SensingConfig { contact_threshold_n: 0.05, contact_hysteresis_n: 0.02, ..SensingConfig::default() };
        let out = run(&config, 1, 5);
        assert!(out.iter().all(|s| s.fingertips[0].touching() && !s.fingertips[2].touching()));
        assert_eq!(out[0].fingertips[2], FingertipContact::NONE);
    }

    #[test]
    fn every_model_is_reproducible_from_its_seed() {
        for sensor in [SensorPreset::Paper, SensorPreset::Biotac, SensorPreset::Uskin] {
            let mut config = sensor.sensing();
            config.dropout_probability = 0.01;
            config.pose_position_sigma_m = 0.001;
            config.pose_orientation_sigma_rad = 0.01;
            assert_eq!(run(&config, 5, 300), run(&config, 5, 300), "{sensor:?}");
            assert_ne!(run(&config, 5, 300), run(&config, 6, 300), "{sensor:?}");
        }
    }
}
