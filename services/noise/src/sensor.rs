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
