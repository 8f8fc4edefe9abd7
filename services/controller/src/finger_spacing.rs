//! Finger motion coordination (the paper's open point §5 (ii)): no fingertip is stepped
//! towards a neighbour that is already close.
//!
//! The force planner's directions point at the contacts' centroid; for fingers spread along
//! an object they are mostly sideways, outside the friction cone, so the outer fingertips
//! slip inwards into the middle one. This uses only the hand's own kinematics (where its
//! fingertips are), never anything about the object.

use inhand_frames::FINGERS;
use nalgebra::{Point3, Vector3};

/// Removes from each step `u_i` the part that would bring fingertip `i` closer to another
/// fingertip whose centre is nearer than `min_distance_m`.
pub fn keep_fingertips_apart(
    steps: &mut [Vector3<f64>; FINGERS],
    tip_centres: &[Point3<f64>; FINGERS],
    min_distance_m: f64,
) {
    for i in 0..FINGERS {
        for j in 0..FINGERS {
            if i == j {
                continue;
            }
            let apart = tip_centres[j] - tip_centres[i];
            let distance = apart.norm();
            if distance >= min_distance_m || distance < 1e-9 {
                continue;
            }
            let towards = apart / distance;
            let closing = steps[i].dot(&towards);
            if closing > 0.0 {
                steps[i] -= towards * closing;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    //! Close fingertips never step towards each other; distant ones and motions apart are
    //! left alone.
    use super::*;

    #[test]
    fn close_fingertips_lose_only_the_closing_part_of_their_step() {
        let tips = [
            Point3::new(0.0, -0.05, 0.0),
            Point3::new(0.021, 0.0, 0.0),
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(-0.03, 0.0, 0.0),
        ];
        let mut steps = [
            Vector3::new(0.0, 0.001, 0.0),
            Vector3::new(-0.001, -0.001, 0.0), // first: towards the middle and down
            Vector3::new(0.001, 0.0, 0.0),     // middle: towards the first
            Vector3::new(0.001, 0.0, 0.0),     // ring: towards the middle, but far away
        ];
        keep_fingertips_apart(&mut steps, &tips, 0.023);
        assert_eq!(steps[0], Vector3::new(0.0, 0.001, 0.0));
        assert!((steps[1] - Vector3::new(0.0, -0.001, 0.0)).norm() < 1e-15);
        assert!(steps[2].norm() < 1e-15);
        assert_eq!(steps[3], Vector3::new(0.001, 0.0, 0.0));
    }

    #[test]
    fn stepping_apart_is_allowed() {
        let tips =
            [Point3::new(0.0, -0.05, 0.0), Point3::new(0.02, 0.0, 0.0), Point3::origin(), Point3::new(-0.04, 0.0, 0.0)];
        let mut steps = [Vector3::zeros(), Vector3::new(0.001, 0.0, 0.0), Vector3::zeros(), Vector3::zeros()];
        keep_fingertips_apart(&mut steps, &tips, 0.023);
        assert_eq!(steps[1], Vector3::new(0.001, 0.0, 0.0));
    }
}
