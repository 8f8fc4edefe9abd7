//! The tactile sensors and the pose estimate as the controller receives them: from the
//! simulator's perfect contacts, each fingertip's reading goes through the tactel grid, its
//! per-episode bias, its (white or correlated) noise and the force's resolution, then the
//! sensor's own contact detection and dropouts; the object pose gets the estimate's noise.
//! Each stream is sampled at its own rate and arrives its own latency late
//! ([`SampledStream`]); the joint encoders stay at the cycle's rate, undelayed. A dropout flags
//! a fingertip's sample invalid (its contact fields then read as no contact). Every model is
//! off at its zero, and with all of them off a state passes through bit for bit.

use crate::detection::Detector;
use crate::latency::SampledStream;
use crate::ou::Noise;
use crate::tactels::{TactelGrid, sense_in_palm};
use inhand_frames::{
    FINGERS, FingertipContact, Pose, STATE_FLAG_POSE_INVALID, STATE_FLAGS_INVALID, SimState, state_flag_tip_invalid,
};
use inhand_model::config::SensingConfig;
use inhand_model::hand::HandModel;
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

/// How dropouts come: the chance per cycle that one starts and how long it lasts.
#[derive(Debug, Clone, Copy)]
struct Dropouts {
    start_probability: f64,
    /// Burst length in cycles, drawn uniformly from this range (inclusive).
    cycles: (u32, u32),
}

impl Dropouts {
    fn new(c: &SensingConfig, dt_s: f64) -> Self {
        let cycles = if c.dropout_burst_max_s > 0.0 {
            let to_cycles = |s: f64| ((s / dt_s).round() as u32).max(1);
            (to_cycles(c.dropout_burst_min_s), to_cycles(c.dropout_burst_max_s))
        } else {
            (c.dropout_cycles, c.dropout_cycles)
        };
        let start_probability = if c.dropout_fraction > 0.0 {
            // A share f of the time lost in bursts of mean length L̄: p·L̄ / (1 + p·L̄) = f.
            let mean = f64::from(cycles.0 + cycles.1) / 2.0;
            c.dropout_fraction / (mean * (1.0 - c.dropout_fraction))
        } else {
            c.dropout_probability
        };
        Self { start_probability, cycles }
    }
}

/// A tactile sample: the four readings and which of them are invalid.
type TactileSample = ([FingertipContact; FINGERS], u32);

/// The whole sensing model of one episode.
pub struct SensorModel {
    config: SensingConfig,
    rng: StdRng,
    tips: [Fingertip; FINGERS],
    pose_noise: [Noise; 6],
    grid: Option<(HandModel, TactelGrid)>,
    dropouts: Dropouts,
    tactile: SampledStream<TactileSample>,
    pose: SampledStream<Pose>,
    cycle: u64,
}

impl SensorModel {
    /// `config` with its white-noise σ already the episode's; `dt_s` the control period.
    pub fn new(config: &SensingConfig, seed: u64, dt_s: f64) -> Self {
        let mut rng = StdRng::seed_from_u64(seed);
        let tau = config.correlation_time_s;
        // Correlated noise evolves from one sample to the next.
        let period = |rate_hz: f64| if rate_hz > 0.0 { (1.0 / rate_hz).max(dt_s) } else { dt_s };
        let tactile_dt_s = period(config.tactile_rate_hz);
        let noise = |sigma: f64| Noise::new(sigma, tau, tactile_dt_s);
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
        // The pose estimate's noise is white: drawn afresh for every pose sample.
        let pose_noise = std::array::from_fn(|k| {
            Noise::new(if k < 3 { config.pose_position_sigma_m } else { config.pose_orientation_sigma_rad }, 0.0, dt_s)
        });
        let grid = (config.tactel_pitch_m > 0.0).then(|| {
            let hand = HandModel::shadow();
            let radius = hand.chains[0].tip_radius_m;
            (hand, TactelGrid::new(radius, config.tactel_pitch_m))
        });
        Self {
            config: config.clone(),
            rng,
            tips,
            pose_noise,
            grid,
            dropouts: Dropouts::new(config, dt_s),
            tactile: SampledStream::new(config.tactile_rate_hz, config.tactile_latency_s, dt_s),
            pose: SampledStream::new(config.pose_rate_hz, config.pose_latency_s, dt_s),
            cycle: 0,
        }
    }

    /// The state as the sensors deliver it.
    pub fn apply(&mut self, state: &SimState) -> SimState {
        let k = self.cycle;
        self.cycle += 1;
        let time_ns = state.header.sim_time_ns;
        let tactile_due = self.tactile.samples_at(k);
        let mut readings = state.fingertips;
        let mut invalid = 0;
        for (i, reading) in readings.iter_mut().enumerate() {
            if tactile_due {
                self.sense_fingertip(i, reading, state);
            }
            // A dropout is a span of time: a sample taken in it is flagged invalid.
            let tip = &mut self.tips[i];
            if self.dropouts.start_probability > 0.0 {
                if tip.dropout_left == 0 && self.rng.random::<f64>() < self.dropouts.start_probability {
                    let (lo, hi) = self.dropouts.cycles;
                    tip.dropout_left = if lo == hi { lo } else { self.rng.random_range(lo..=hi) };
                }
                if tip.dropout_left > 0 {
                    tip.dropout_left -= 1;
                    if tactile_due {
                        *reading = FingertipContact::NONE;
                        invalid |= state_flag_tip_invalid(i);
                    }
                }
            }
        }
        if tactile_due {
            self.tactile.push(k, time_ns, (readings, invalid));
        }
        if self.pose.samples_at(k) {
            let pose = self.sense_pose(&state.object_pose_palm);
            self.pose.push(k, time_ns, pose);
        }

        let mut sensed = *state;
        // Until a stream's first sample arrives, its first one stands in, flagged invalid.
        let ((tactile_time_ns, (fingertips, tips_invalid)), tactile_arrived) = self.tactile.deliver_or_first(k);
        let ((pose_time_ns, pose), pose_arrived) = self.pose.deliver_or_first(k);
        let mut flags = if tactile_arrived { tips_invalid } else { STATE_FLAGS_INVALID & !STATE_FLAG_POSE_INVALID };
        if !pose_arrived {
            flags |= STATE_FLAG_POSE_INVALID;
        }
        sensed.fingertips = fingertips;
        sensed.object_pose_palm = pose;
        sensed.tactile_time_ns = tactile_time_ns;
        sensed.pose_time_ns = pose_time_ns;
        sensed.header.flags = flags;
        sensed
    }

    /// One fingertip's sample: tactels, bias, noise, the force reading and detection.
    fn sense_fingertip(&mut self, i: usize, reading: &mut FingertipContact, state: &SimState) {
        let c = &self.config;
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
            reading.in_contact = u32::from(tip.detector.update(force, c.contact_threshold_n, c.contact_hysteresis_n));
            if !reading.touching() {
                *reading = FingertipContact::NONE;
            }
        }
    }

    /// One pose sample: position noise per axis and a small rotation.
    fn sense_pose(&mut self, pose: &Pose) -> Pose {
        if self.pose_noise.iter().all(Noise::is_off) {
            return *pose;
        }
        let mut draws = [0.0; 6];
        for (k, noise) in self.pose_noise.iter_mut().enumerate() {
            if !noise.is_off() {
                draws[k] = noise.next(&mut self.rng);
            }
        }
        let pose = pose.to_isometry();
        let shift = Translation3::new(draws[0], draws[1], draws[2]);
        let turn = UnitQuaternion::from_scaled_axis(Vector3::new(draws[3], draws[4], draws[5]));
        Pose::from_isometry(&nalgebra::Isometry3::from_parts(shift * pose.translation, turn * pose.rotation))
    }
}

#[cfg(test)]
mod tests {
    //! Each model measured from its samples: the dropout rate and its bursts, the latency to
    //! the cycle, the biases fixed per episode, the detection threshold, every model's seeded
    //! reproducibility, and the bit-exact pass-through with everything off.
    use super::*;
    use inhand_frames::FrameHeader;
    use inhand_model::config::SensorPreset;

    fn state(k: u64) -> SimState {
        let touching =
            |f: f64| FingertipContact { location_palm_m: [0.01, -0.04, 0.12], force_n: f, in_contact: 1, _reserved: 0 };
        SimState {
            header: FrameHeader { seq: k, ..FrameHeader::ZERO },
            joint_angles_rad: [0.3; 17],
            fingertips: [touching(1.0), touching(0.5 + k as f64 * 1e-3), touching(0.04), FingertipContact::NONE],
            object_pose_palm: Pose::IDENTITY,
            tactile_time_ns: 0,
            pose_time_ns: 0,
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
        assert!(out.iter().all(|s| s.fingertips[0].touching() == s.tip_valid(0)), "a dropout is flagged invalid");
        let starts = missing.windows(2).filter(|w| !w[0] && w[1]).count();
        let runs: Vec<usize> = missing.split(|m| !m).map(<[bool]>::len).filter(|n| *n > 0).collect();
        // A burst starts with probability p in each cycle the reading is there.
        let there = missing.iter().filter(|m| !**m).count();
        let rate = starts as f64 / there as f64;
        assert!((rate / 0.02 - 1.0).abs() < 0.05, "burst rate {rate}");
        assert!(runs.iter().all(|n| n % 5 == 0), "bursts last 5 cycles (or back-to-back multiples)");
    }

    #[test]
    fn each_stream_arrives_exactly_its_latency_late_at_its_rate_and_joints_do_not() {
        let config = SensingConfig {
            tactile_rate_hz: 100.0,
            tactile_latency_s: 0.007,
            pose_rate_hz: 30.0,
            pose_latency_s: 0.04,
            ..SensingConfig::default()
        };
        let moving = |k: u64| {
            let mut s = state(k);
            s.header.sim_time_ns = k * 1_000_000;
            s.object_pose_palm.position_m[1] = k as f64 * 1e-4;
            s.joint_angles_rad[0] = k as f64 * 1e-3;
            s
        };
        let mut model = SensorModel::new(&config, 1, 0.001);
        let out: Vec<SimState> = (0..200).map(|k| model.apply(&moving(k))).collect();
        for (k, s) in out.iter().enumerate() {
            let k = k as u64;
            assert_eq!(s.header.seq, k, "the header stays the cycle's own");
            assert_eq!(s.joint_angles_rad, moving(k).joint_angles_rad, "encoders are undelayed");
            // Tactile: sampled in cycles 0, 10, 20 …, each arriving 7 cycles later.
            if k < 7 {
                assert_eq!(s.header.flags & 0b1111, 0b1111, "cycle {k}: no tactile sample yet");
            } else {
                let sampled = (k - 7) / 10 * 10;
                assert_eq!(s.fingertips, moving(sampled).fingertips, "cycle {k}");
                assert_eq!(s.tactile_time_ns, sampled * 1_000_000, "cycle {k}");
                assert!(s.tip_valid(0), "cycle {k}");
            }
            // Pose: sampled in cycles 0, 34, 67, 100, 134, 167 …, arriving 40 cycles later.
            if k < 40 {
                assert!(!s.pose_valid(), "cycle {k}: no pose yet");
            } else {
                let sampled = [0u64, 34, 67, 100, 134, 167].into_iter().rfind(|c| c + 40 <= k).unwrap();
                assert!(s.pose_valid());
                assert_eq!(s.object_pose_palm, moving(sampled).object_pose_palm, "cycle {k}");
                assert_eq!(s.pose_time_ns, sampled * 1_000_000, "cycle {k}");
            }
        }
    }

    #[test]
    fn pose_noise_is_drawn_once_per_pose_sample() {
        let config = SensingConfig { pose_rate_hz: 50.0, pose_position_sigma_m: 0.001, ..SensingConfig::default() };
        let out = run(&config, 3, 100);
        for k in 0..100 {
            assert_eq!(out[k].object_pose_palm, out[k / 20 * 20].object_pose_palm, "held between samples");
        }
        assert_ne!(out[0].object_pose_palm, out[20].object_pose_palm, "each sample its own draw");
    }

    #[test]
    fn burst_dropouts_lose_their_share_of_the_time_and_flag_samples_invalid() {
        let config = SensingConfig {
            dropout_fraction: 0.05,
            dropout_burst_min_s: 0.001,
            dropout_burst_max_s: 0.02,
            ..SensingConfig::default()
        };
        let out = run(&config, 4, 200_000);
        let invalid: Vec<bool> = out.iter().map(|s| !s.tip_valid(0)).collect();
        let share = invalid.iter().filter(|m| **m).count() as f64 / invalid.len() as f64;
        assert!((share - 0.05).abs() < 0.005, "share lost {share}");
        let longest = invalid.split(|m| !m).map(<[bool]>::len).max().unwrap();
        assert!((20..=60).contains(&longest), "bursts of up to 20 cycles (back to back rarely): {longest}");
        // An invalid reading says nothing; a valid one is the contact.
        for s in &out {
            assert_eq!(s.tip_valid(0), s.fingertips[0].touching());
            assert!(s.pose_valid());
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
        for sensor in [SensorPreset::Paper, SensorPreset::Biotac, SensorPreset::Uskin, SensorPreset::Realistic] {
            let mut config = sensor.sensing();
            if config.dropout_fraction == 0.0 {
                config.dropout_probability = 0.01;
            }
            config.pose_position_sigma_m = 0.001;
            config.pose_orientation_sigma_rad = 0.01;
            assert_eq!(run(&config, 5, 300), run(&config, 5, 300), "{sensor:?}");
            assert_ne!(run(&config, 5, 300), run(&config, 6, 300), "{sensor:?}");
        }
    }
}
