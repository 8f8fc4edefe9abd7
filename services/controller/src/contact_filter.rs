//! Low-pass filtering of the tactile readings, before the planners see them.
//!
//! Tactile noise is white from cycle to cycle while the quantities it hides change slowly:
//! a contact that does not slide stands still in the object's frame (the paper's
//! micro-manipulation assumption), so its location is filtered there and carried along with
//! the measured object pose; the force magnitude is filtered in time. A first-order filter
//! with time constant τ at step dt cuts white noise's σ by about √(dt / 2τ). A contact that
//! starts (or starts again) begins from its first reading. A reading the sensor flagged
//! invalid (a dropout) is no news: the contact keeps its filtered state and stays touching
//! (with no filter, its last valid reading); only a valid reading of no contact ends it.
//! A contact that ends and starts again within `memory_s` (force noise dipping under the
//! sensor's threshold for a sample) resumes from its filtered location, not from one noisy
//! reading: the location is where the fingertip still is on the object.

use inhand_frames::{FINGERS, FingertipContact};
use nalgebra::{Isometry3, Point3};

#[derive(Debug, Clone)]
pub struct ContactFilter {
    /// Filtered location in the object frame and filtered force, per touching finger.
    state: [Option<(Point3<f64>, f64)>; FINGERS],
    /// The last valid reading of each finger, for invalid ones.
    last_valid: [FingertipContact; FINGERS],
    /// A contact that just ended: its filtered location (object frame) and the time since.
    ended: [Option<(Point3<f64>, f64)>; FINGERS],
}

/// The filter's times, seconds: the location's and the force's time constants (0: the raw
/// reading), and how long an ended contact's location is kept for it to resume (0: never).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterTimes {
    pub location_s: f64,
    pub force_s: f64,
    pub memory_s: f64,
}

/// The weight of a new reading in a first-order filter with time constant `tau_s`.
fn weight(dt_s: f64, tau_s: f64) -> f64 {
    if tau_s <= 0.0 { 1.0 } else { dt_s / (tau_s + dt_s) }
}

impl Default for ContactFilter {
    fn default() -> Self {
        Self { state: [None; FINGERS], last_valid: [FingertipContact::NONE; FINGERS], ended: [None; FINGERS] }
    }
}

impl ContactFilter {
    /// Whether finger `i` had a contact after the last update.
    pub fn touching(&self, i: usize) -> bool {
        self.state[i].is_some()
    }

    /// Filters this cycle's readings; `object` is the measured object pose (palm frame).
    pub fn update(
        &mut self,
        readings: &[FingertipContact; FINGERS],
        valid: &[bool; FINGERS],
        object: &Isometry3<f64>,
        dt_s: f64,
        times: FilterTimes,
    ) -> [FingertipContact; FINGERS] {
        let FilterTimes { location_s: location_tau_s, force_s: force_tau_s, memory_s } = times;
        let (a_location, a_force) = (weight(dt_s, location_tau_s), weight(dt_s, force_tau_s));
        let mut filtered = *readings;
        for (i, reading) in readings.iter().enumerate() {
            if let Some((_, age_s)) = &mut self.ended[i] {
                *age_s += dt_s;
            }
            if self.ended[i].is_some_and(|(_, age_s)| age_s > memory_s) {
                self.ended[i] = None;
            }
            if !valid[i] {
                // A filter state exists exactly while the last valid reading touched.
                filtered[i] = self.last_valid[i];
                if let Some((location, force)) = self.state[i] {
                    if location_tau_s > 0.0 {
                        filtered[i].location_palm_m = (object * location).coords.into();
                    }
                    if force_tau_s > 0.0 {
                        filtered[i].force_n = force;
                    }
                }
                continue;
            }
            self.last_valid[i] = *reading;
            if !reading.touching() {
                if let Some((location, _)) = self.state[i].take() {
                    self.ended[i] = Some((location, 0.0));
                }
                continue;
            }
            let location = object.inverse_transform_point(&Point3::from(reading.location_palm_m));
            let start = self.ended[i].take().map_or(location, |(remembered, _)| remembered);
            let (mean_location, mean_force) = self.state[i].get_or_insert((start, reading.force_n));
            *mean_location += (location - *mean_location) * a_location;
            *mean_force += (reading.force_n - *mean_force) * a_force;
            // A zero time constant passes the reading on bit for bit (the paper's controller).
            if location_tau_s > 0.0 {
                filtered[i].location_palm_m = (object * *mean_location).coords.into();
            }
            if force_tau_s > 0.0 {
                filtered[i].force_n = *mean_force;
            }
        }
        filtered
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    fn times(location_s: f64, force_s: f64, memory_s: f64) -> FilterTimes {
        FilterTimes { location_s, force_s, memory_s }
    }

    fn contact(location: Point3<f64>, force_n: f64) -> FingertipContact {
        FingertipContact { location_palm_m: location.coords.into(), force_n, in_contact: 1, _reserved: 0 }
    }

    #[test]
    fn zero_time_constants_pass_readings_through() {
        let mut filter = ContactFilter::default();
        let readings = [contact(Point3::new(0.01, 0.02, 0.03), 0.7); FINGERS];
        let object = Isometry3::translation(0.0, 0.05, 0.1);
        for _ in 0..3 {
            let out = filter.update(&readings, &[true; FINGERS], &object, 0.001, times(0.0, 0.0, 0.0));
            for i in 0..FINGERS {
                assert_eq!(out[i].location_palm_m, readings[i].location_palm_m);
                assert_eq!(out[i].force_n, 0.7);
            }
        }
    }

    #[test]
    fn a_contact_fixed_to_a_moving_object_follows_it_without_lag() {
        // The object turns and moves; the contact point stays put on it, so the filtered
        // location is exactly the object-fixed point even with a long time constant.
        let mut filter = ContactFilter::default();
        let on_object = Point3::new(0.0, 0.014, 0.01);
        for k in 0..500 {
            let t = k as f64 * 0.001;
            let object = Isometry3::from_parts(
                Translation3::new(0.01 * t, 0.05, 0.1),
                UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.4 * t),
            );
            let out = filter.update(
                &[contact(object * on_object, 1.0); FINGERS],
                &[true; FINGERS],
                &object,
                0.001,
                times(0.5, 0.0, 0.0),
            );
            let error = (Vector3::from(out[0].location_palm_m) - (object * on_object).coords).norm();
            assert!(error < 1e-12, "step {k}: {error}");
        }
    }

    #[test]
    fn white_noise_shrinks_by_the_square_root_of_the_averaging_time() {
        let mut filter = ContactFilter::default();
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let noise = Normal::new(0.0, 1.0).unwrap();
        let object = Isometry3::identity();
        let (dt, tau) = (0.001, 0.05);
        let mut outputs = Vec::new();
        for k in 0..20_000 {
            let reading = contact(Point3::new(0.0, 0.0, 0.0), 1.0 + noise.sample(&mut rng));
            let out = filter.update(&[reading; FINGERS], &[true; FINGERS], &object, dt, times(0.0, tau, 0.0));
            if k > 1000 {
                outputs.push(out[0].force_n);
            }
        }
        let mean = outputs.iter().sum::<f64>() / outputs.len() as f64;
        let sigma = (outputs.iter().map(|f| (f - mean).powi(2)).sum::<f64>() / outputs.len() as f64).sqrt();
        let expected = (dt / (2.0 * tau)).sqrt();
        assert!((mean - 1.0).abs() < 0.02, "mean {mean}");
        assert!((sigma / expected - 1.0).abs() < 0.15, "σ {sigma}, expected about {expected}");
    }

    #[test]
    fn a_lost_contact_starts_again_from_its_first_reading() {
        let mut filter = ContactFilter::default();
        let object = Isometry3::identity();
        let at = |x: f64| [contact(Point3::new(x, 0.0, 0.0), 1.0); FINGERS];
        let all = [true; FINGERS];
        filter.update(&at(0.0), &all, &object, 0.001, times(1.0, 1.0, 0.0));
        let mut lost = at(0.0);
        lost[0].in_contact = 0;
        filter.update(&lost, &all, &object, 0.001, times(1.0, 1.0, 0.0));
        let out = filter.update(&at(0.02), &all, &object, 0.001, times(1.0, 1.0, 0.0));
        assert_eq!(out[0].location_palm_m[0], 0.02);
        assert!(out[1].location_palm_m[0] < 0.001, "finger 1 kept its history");
    }

    #[test]
    fn a_contact_that_resumes_within_the_memory_keeps_its_filtered_location() {
        let object = Isometry3::identity();
        let at = |x: f64| [contact(Point3::new(x, 0.0, 0.0), 1.0); FINGERS];
        let all = [true; FINGERS];
        let mut lost = at(0.0);
        lost[0].in_contact = 0;
        for (gap, memory_s, expected) in [(10, 0.05, 0.0), (60, 0.05, 0.02), (1, 0.0, 0.02)] {
            let mut filter = ContactFilter::default();
            // Long time constants: the resumed state is visible whole in the first output.
            filter.update(&at(0.0), &all, &object, 0.001, times(1e9, 1.0, memory_s));
            for _ in 0..gap {
                let out = filter.update(&lost, &all, &object, 0.001, times(1e9, 1.0, memory_s));
                assert!(!out[0].touching(), "a valid reading of no contact ends it");
            }
            // The contact starts again 2 cm away (one noisy reading).
            let out = filter.update(&at(0.02), &all, &object, 0.001, times(1e9, 1.0, memory_s));
            let x = out[0].location_palm_m[0];
            assert!((x - expected).abs() < 1e-9, "gap {gap} ms, memory {memory_s} s: {x}");
        }
    }

    #[test]
    fn an_invalid_reading_is_never_a_lost_contact() {
        let object = Isometry3::identity();
        for tau in [0.0, 0.1] {
            let mut filter = ContactFilter::default();
            let touching = [contact(Point3::new(0.01, 0.0, 0.0), 0.8); FINGERS];
            filter.update(&touching, &[true; FINGERS], &object, 0.001, times(tau, tau, 0.0));
            // A dropout: the sensor flags the sample and reports nothing.
            let mut dropped = touching;
            dropped[2] = FingertipContact::NONE;
            let valid = [true, true, false, true];
            for _ in 0..20 {
                let out = filter.update(&dropped, &valid, &object, 0.001, times(tau, tau, 0.0));
                assert!(out[2].touching(), "τ {tau}: an invalid sample keeps the contact");
                assert_eq!(out[2].force_n, 0.8);
                assert_eq!(out[2].location_palm_m, [0.01, 0.0, 0.0]);
            }
            // A valid reading of no contact ends it.
            let out = filter.update(&dropped, &[true; FINGERS], &object, 0.001, times(tau, tau, 0.0));
            assert!(!out[2].touching());
            // An invalid sample of a finger that was not touching stays not touching.
            let out = filter.update(&dropped, &valid, &object, 0.001, times(tau, tau, 0.0));
            assert!(!out[2].touching());
        }
    }
}
