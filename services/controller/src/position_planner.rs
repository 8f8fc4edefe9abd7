//! Contact position planner (paper eq. 1–2).
//!
//! Under the micro-manipulation assumption the contacts stay fixed to the object for one
//! cycle, so moving the object from `O` to `O'` moves each contact `p_i` to
//! `p'_i = O · M · O⁻¹ · p_i` with `M = O⁻¹ · O'`.

use nalgebra::{Isometry3, Point3, Vector3};

/// The object motion `M = O⁻¹ · O'` (eq. 1), in the object's frame.
pub fn object_motion(current: &Isometry3<f64>, target: &Isometry3<f64>) -> Isometry3<f64> {
    current.inverse() * target
}

/// The step `Δp_i = p'_i − p_i` that keeps a contact fixed to the object (eq. 2).
pub fn contact_step(current: &Isometry3<f64>, target: &Isometry3<f64>, contact: &Point3<f64>) -> Vector3<f64> {
    let motion = object_motion(current, target);
    let moved = current * (motion * (current.inverse() * contact));
    moved - contact
}

#[cfg(test)]
mod tests {
    //! A pure translation moves every contact by the same step; under a rotation each contact
    //! keeps its position in the object frame.
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn object() -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::new(0.01, -0.05, 0.1), UnitQuaternion::from_euler_angles(0.2, -0.4, 1.0))
    }

    fn contacts() -> [Point3<f64>; 4] {
        [
            Point3::new(0.01, -0.08, 0.08),
            Point3::new(0.03, -0.03, 0.12),
            Point3::new(0.01, -0.03, 0.12),
            Point3::new(-0.01, -0.03, 0.12),
        ]
    }

    #[test]
    fn a_pure_translation_gives_equal_steps() {
        let o = object();
        let shift = Vector3::new(0.001, -0.004, 0.0025);
        let target = Isometry3::from_parts(Translation3::from(o.translation.vector + shift), o.rotation);
        for c in contacts() {
            assert!((contact_step(&o, &target, &c) - shift).norm() < 1e-15);
        }
    }

    #[test]
    fn under_a_rotation_contacts_stay_fixed_in_the_object_frame() {
        let o = object();
        let turn = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.2);
        let target = Isometry3::from_parts(o.translation, turn * o.rotation);
        for c in contacts() {
            let moved = c + contact_step(&o, &target, &c);
            let before = o.inverse() * c;
            let after = target.inverse() * moved;
            assert!((before - after).norm() < 1e-15, "{before} became {after}");
            // The contact's distance to the rotation centre is kept, and it did move.
            let centre = Point3::from(o.translation.vector);
            assert!(((moved - centre).norm() - (c - centre).norm()).abs() < 1e-15);
        }
        let step = contact_step(&o, &target, &contacts()[0]);
        assert!(step.norm() > 1e-3);
    }

    #[test]
    fn no_motion_no_step() {
        let o = object();
        for c in contacts() {
            assert!(contact_step(&o, &o, &c).norm() < 1e-16);
        }
    }
}
