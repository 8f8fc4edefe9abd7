//! Low-pass filtering of the tactile readings, before the planners see them.
//!
//! Tactile noise is white from cycle to cycle while the quantities it hides change slowly:
//! a contact that does not slide stands still in the object's frame (the paper's
//! micro-manipulation assumption), so its location is filtered there and carried along with
//! the measured object pose; the force magnitude is filtered in time. A first-order filter
//! with time constant τ at step dt cuts white noise's σ by about √(dt / 2τ). A contact that
//! starts (or starts again) begins from its first reading.

use inhand_shared::frames::{FINGERS, FingertipContact};
use nalgebra::{Isometry3, Point3};

#[derive(Debug, Clone, Default)]
pub struct ContactFilter {
    /// Filtered location in the object frame and filtered force, per touching finger.
    state: [Option<(Point3<f64>, f64)>; FINGERS],
}

/// The weight of a new reading in a first-order filter with time constant `tau_s`.
fn weight(dt_s: f64, tau_s: f64) -> f64 {
    if tau_s <= 0.0 { 1.0 } else { dt_s / (tau_s + dt_s) }
}

impl ContactFilter {
    /// Filters this cycle's readings; `object` is the measured object pose (palm frame).
    pub fn update(
        &mut self,
        readings: &[FingertipContact; FINGERS],
        object: &Isometry3<f64>,
        dt_s: f64,
        location_tau_s: f64,
        force_tau_s: f64,
    ) -> [FingertipContact; FINGERS] {
        let (a_location, a_force) = (weight(dt_s, location_tau_s), weight(dt_s, force_tau_s));
        let mut filtered = *readings;
        for (i, reading) in readings.iter().enumerate() {
            if !reading.touching() {
                self.state[i] = None;
                continue;
            }
            let location = object.inverse_transform_point(&Point3::from(reading.location_palm_m));
            let (mean_location, mean_force) = self.state[i].get_or_insert((location, reading.force_n));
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

    fn contact(location: Point3<f64>, force_n: f64) -> FingertipContact {
        FingertipContact { location_palm_m: location.coords.into(), force_n, in_contact: 1, _reserved: 0 }
    }

    #[test]
    fn zero_time_constants_pass_readings_through() {
        let mut filter = ContactFilter::default();
        let readings = [contact(Point3::new(0.01, 0.02, 0.03), 0.7); FINGERS];
        let object = Isometry3::translation(0.0, 0.05, 0.1);
        for _ in 0..3 {
            let out = filter.update(&readings, &object, 0.001, 0.0, 0.0);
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
            let out = filter.update(&[contact(object * on_object, 1.0); FINGERS], &object, 0.001, 0.5, 0.0);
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
            let out = filter.update(&[reading; FINGERS], &object, dt, 0.0, tau);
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
        filter.update(&at(0.0), &object, 0.001, 1.0, 1.0);
        let mut lost = at(0.0);
        lost[0].in_contact = 0;
        filter.update(&lost, &object, 0.001, 1.0, 1.0);
        let out = filter.update(&at(0.02), &object, 0.001, 1.0, 1.0);
        assert_eq!(out[0].location_palm_m[0], 0.02);
        assert!(out[1].location_palm_m[0] < 0.001, "finger 1 kept its history");
    }
}
