//! The grasp's internal motion: the part of the fingertips' motions that squeezes the object
//! rather than moving it.
//!
//! Eq. 6 adds a force branch to each finger's position step. Where the fingers oppose each
//! other, a position error of the object and force integrals of opposite signs on opposite
//! fingers cancel finger by finger: every force is as planned, every finger stands still, and
//! the object stays off its reference with nothing left to drive it back (measured: 0.5 mm
//! after a 5 mm step, a tenth of the motion). Split as Yoshikawa and Nagai split contact
//! forces, the motions at the contacts are a rigid motion of the object (to first order, a
//! translation and a turn) plus an internal part, which changes the distances between the
//! contacts and so their forces. With the force branch's rigid part removed the force loop
//! controls only the squeeze and the position branch, which already integrates through the
//! accumulating targets, alone moves the object: an equilibrium then has no position error.

use inhand_frames::FINGERS;
use nalgebra::{Matrix3, Point3, Vector3};

/// Removes from `motions` (one per finger, at `points`) their least-squares rigid motion over
/// the fingers in `included`; the others are left as they are. Fewer than two included
/// fingers have no internal motion: nothing is changed.
pub fn remove_rigid_motion(
    points: &[Point3<f64>; FINGERS],
    motions: &mut [Vector3<f64>; FINGERS],
    included: &[bool; FINGERS],
) {
    let n = included.iter().filter(|&&i| i).count();
    if n < 2 {
        return;
    }
    let fingers = || (0..FINGERS).filter(|&i| included[i]);
    let centroid = fingers().fold(Vector3::zeros(), |a, i| a + points[i].coords) / n as f64;
    // About the centroid the translation and the turn decouple: v is the mean motion and ω
    // solves J·ω = Σ rᵢ × mᵢ, J = Σ (|rᵢ|²·I − rᵢ·rᵢᵀ) (the contacts' "inertia").
    let mut translation = Vector3::zeros();
    let mut moment = Vector3::zeros();
    let mut inertia = Matrix3::zeros();
    for i in fingers() {
        let r = points[i].coords - centroid;
        translation += motions[i];
        moment += r.cross(&motions[i]);
        inertia += Matrix3::identity() * r.norm_squared() - r * r.transpose();
    }
    translation /= n as f64;
    // Collinear contacts leave the turn about their line undetermined (and it moves none of
    // them): a pseudo-inverse.
    let eigen = inertia.symmetric_eigen();
    let largest = eigen.eigenvalues.iter().fold(0.0f64, |a, &v| a.max(v));
    let mut turn = Vector3::zeros();
    for k in 0..3 {
        let value = eigen.eigenvalues[k];
        if value > 1e-9 * largest && value > 0.0 {
            let axis = eigen.eigenvectors.column(k);
            turn += axis * (axis.dot(&moment) / value);
        }
    }
    for i in fingers() {
        let r = points[i].coords - centroid;
        motions[i] -= translation + turn.cross(&r);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    /// The thumb opposing three fingers in a row, as on the cylinder.
    const POINTS: [[f64; 3]; FINGERS] =
        [[0.0, -0.014, 0.0], [0.0, 0.014, 0.033], [0.0, 0.014, 0.0], [0.0, 0.014, -0.033]];

    fn points() -> [Point3<f64>; FINGERS] {
        POINTS.map(Point3::from)
    }

    #[test]
    fn a_rigid_motion_of_the_contacts_is_removed_whole() {
        let p = points();
        let (turn, shift) = (Vector3::new(0.002, -0.001, 0.003), Vector3::new(1e-4, -2e-4, 5e-5));
        // A small rigid motion to first order: removed to rounding.
        let mut motions = std::array::from_fn(|i| shift + turn.cross(&p[i].coords));
        remove_rigid_motion(&p, &mut motions, &[true; FINGERS]);
        assert!(motions.iter().all(|m| m.norm() < 1e-18), "{motions:?}");
        // A finite turn of milliradians: what is left is second order (θ²·r/2, 0.2 µm).
        let rotation = UnitQuaternion::from_scaled_axis(turn);
        let mut motions = std::array::from_fn(|i| rotation * p[i].coords + shift - p[i].coords);
        remove_rigid_motion(&p, &mut motions, &[true; FINGERS]);
        assert!(motions.iter().all(|m| m.norm() < 3e-7), "{motions:?}");
    }

    #[test]
    fn a_squeeze_is_kept_and_moves_the_contacts_centroid_nowhere() {
        let p = points();
        // The thumb pushes in along +y, each finger along −y.
        let squeeze = [
            Vector3::new(0.0, 3e-5, 0.0),
            Vector3::new(0.0, -1e-5, 0.0),
            Vector3::new(0.0, -1e-5, 0.0),
            Vector3::new(0.0, -1e-5, 0.0),
        ];
        let mut motions = squeeze;
        remove_rigid_motion(&p, &mut motions, &[true; FINGERS]);
        assert!(motions.iter().zip(&squeeze).all(|(m, s)| (m - s).norm() < 1e-15), "{motions:?}");
        // One finger pushing alone: part of its push is a translation, removed; the rest
        // still closes the gap between it and the thumb, and the mean motion is zero.
        let mut alone = [Vector3::zeros(), Vector3::zeros(), Vector3::new(0.0, -4e-5, 0.0), Vector3::zeros()];
        remove_rigid_motion(&p, &mut alone, &[true; FINGERS]);
        let mean = alone.iter().sum::<Vector3<f64>>() / FINGERS as f64;
        assert!(mean.norm() < 1e-15, "{mean}");
        let closing = (alone[0] - alone[2]).y;
        assert!(closing > 1e-5, "thumb and middle finger close by {closing}");
    }

    #[test]
    fn two_contacts_keep_the_motion_along_their_line_and_lone_ones_all() {
        let p = points();
        let included = [true, false, true, false];
        let mut motions = [
            Vector3::new(1e-5, 2e-5, 0.0),
            Vector3::new(0.0, 0.0, 9e-5),
            Vector3::new(-1e-5, -2e-5, 3e-5),
            Vector3::zeros(),
        ];
        let before = motions;
        remove_rigid_motion(&p, &mut motions, &included);
        // The thumb and the middle finger lie along y: only the y-motions that close the gap stay.
        assert!((motions[0] - Vector3::new(0.0, 2e-5, 0.0)).norm() < 1e-15, "{:?}", motions[0]);
        assert!((motions[2] - Vector3::new(0.0, -2e-5, 0.0)).norm() < 1e-15, "{:?}", motions[2]);
        assert_eq!((motions[1], motions[3]), (before[1], before[3]));
        let mut lone = before;
        remove_rigid_motion(&p, &mut lone, &[true, false, false, false]);
        assert_eq!(lone, before);
    }
}
