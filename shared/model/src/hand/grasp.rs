//! The pre-grasp: where the fingertips wait before they close on an object. Scenario
//! knowledge (the simulator knows the object's thickness); the controller never calls this.

use super::model::{Finger, GRASP_CENTRE_PALM, HandModel, grasp_axis_palm};
use inhand_frames::{FINGERS, JOINTS};
use nalgebra::Point3;

/// Palm-x position of the thumb's and the middle fingertip's pre-grasp; the first and ring
/// fingertips sit `spread` to either side.
pub const TIP_CENTRE_X_M: f64 = 0.011;
/// The narrowest spread: the fingertip spheres (2 cm across) still clear each other.
pub const MIN_SPREAD_M: f64 = 0.022;
/// The widest: as far as the abduction joints comfortably reach.
pub const MAX_SPREAD_M: f64 = 0.034;

/// How much of a reference's sweep along the spread narrows it: the whole sweep (24 mm for
/// the figure eight) held fewer of MuJoCo's realistic eights on the tuning seeds (14 of 20,
/// 28 mm 17), and none (34 mm) left the first finger's abduction at its limit in all 20.
pub const SPREAD_PER_SWEEP: f64 = 0.6;

/// The fingertips' spread for an object `half_length_m` long whose reference carries it
/// `sweep_m` along the spread: as wide as its length allows, and narrower with the sweep, so
/// that the outer fingers' abduction joints keep room when the object moves along them.
pub fn finger_spread_m(half_length_m: f64, sweep_m: f64) -> f64 {
    (0.8 * half_length_m).min(MAX_SPREAD_M - SPREAD_PER_SWEEP * sweep_m).max(MIN_SPREAD_M)
}

/// Palm-x positions of the fingertips (thumb, first, middle, ring) for a spread.
pub fn tip_x_positions(spread_m: f64) -> [f64; FINGERS] {
    [TIP_CENTRE_X_M, TIP_CENTRE_X_M + spread_m, TIP_CENTRE_X_M, TIP_CENTRE_X_M - spread_m]
}

/// Half-thickness of the object the grasp centre was chosen for (the preset cylinder).
const REFERENCE_HALF_WIDTH_M: f64 = 0.014;

/// Where the simulator places an object along the grasp axis, from the grasp centre. The
/// thumb works at the edge of its reach; an object thinner than the preset cylinder is moved
/// towards the thumb so that the thumb meets it where it meets the cylinder (held at the
/// grasp centre, a 24 mm cylinder slid 1 mm sideways under translation). Scenario knowledge.
pub fn object_placement_m(half_width_m: f64) -> f64 {
    -(REFERENCE_HALF_WIDTH_M - half_width_m).max(0.0)
}

/// A fingertip the IK could not bring to its pre-grasp point.
#[derive(Debug, Clone, thiserror::Error)]
#[error("the pre-grasp for {object} is out of the hand's reach ({finger:?} {missing_mm:.1} mm short)")]
pub struct Unreachable {
    pub object: String,
    pub finger: Finger,
    pub missing_mm: f64,
}

/// A posture whose fingertip spheres stand `clearance_m` off an object `half_width_m` thick
/// along the grasp axis (thumb on one side, fingers on the other), solved with the hand's IK.
/// The fingers spread along the object's length as far as `half_length_m` allows: adjacent
/// Shadow fingers are only 4 mm apart at the knuckles, and spread fingers collide less.
pub fn pregrasp_posture(
    hand: &HandModel,
    half_width_m: f64,
    half_length_m: f64,
    clearance_m: f64,
    name: &str,
) -> Result<[f64; JOINTS], Unreachable> {
    pregrasp_posture_spread(hand, half_width_m, half_length_m, clearance_m, name, None)
}

/// [`pregrasp_posture`] with the fingertips `spread_m` apart along the object (first to
/// middle, middle to ring) when given, whatever the object's length.
pub fn pregrasp_posture_spread(
    hand: &HandModel,
    half_width_m: f64,
    half_length_m: f64,
    clearance_m: f64,
    name: &str,
    spread_m: Option<f64>,
) -> Result<[f64; JOINTS], Unreachable> {
    let centre = Point3::from(GRASP_CENTRE_PALM) + grasp_axis_palm() * object_placement_m(half_width_m);
    pregrasp_posture_at(hand, &centre, half_width_m, half_length_m, clearance_m, name, spread_m)
}

/// [`pregrasp_posture_spread`] for an object whose centre stands at `centre` (palm frame).
pub fn pregrasp_posture_at(
    hand: &HandModel,
    centre: &Point3<f64>,
    half_width_m: f64,
    half_length_m: f64,
    clearance_m: f64,
    name: &str,
    spread_m: Option<f64>,
) -> Result<[f64; JOINTS], Unreachable> {
    let spread = spread_m.unwrap_or_else(|| finger_spread_m(half_length_m, 0.0));
    let xs = tip_x_positions(spread);
    let axis = grasp_axis_palm();
    let mut q = [0.0; JOINTS];
    for i in [6, 7, 8, 10, 11, 12, 14, 15, 16] {
        q[i] = 0.6;
    }
    q[0] = 0.7;
    q[1] = 0.8;
    for finger in Finger::ALL {
        let side = if finger == Finger::Thumb { -1.0 } else { 1.0 };
        let reach = half_width_m + hand.chain(finger).tip_radius_m + clearance_m;
        let tip =
            Point3::new(centre.x - TIP_CENTRE_X_M + xs[finger.index()], centre.y, centre.z) + axis * (side * reach);
        let (solved, remaining) = if finger == Finger::Thumb {
            // The thumb has DoFs to spare: point it at the object so that its tip, not its
            // middle phalanx, meets the object first.
            solve_with_pointing(hand, finger, &q, &tip, &(axis * -side))
        } else {
            hand.chain(finger).solve_tip_position(&q, &tip, 500)
        };
        if remaining > 1e-4 {
            return Err(Unreachable { object: name.to_string(), finger, missing_mm: remaining * 1e3 });
        }
        q[finger.joint_range()].copy_from_slice(&solved[finger.joint_range()]);
    }
    Ok(q)
}

/// Pointing weight of the thumb's pre-grasp: metres of tip error worth one radian of pointing.
const THUMB_POINTING_WEIGHT_M: f64 = 0.01;

/// Solves the tip position with the finger turned towards `pointing` as far as it goes, from
/// a few seeds; returns the best-pointing exact solution and its remaining distance.
fn solve_with_pointing(
    hand: &HandModel,
    finger: Finger,
    q: &[f64; JOINTS],
    tip: &Point3<f64>,
    pointing: &nalgebra::Vector3<f64>,
) -> ([f64; JOINTS], f64) {
    let chain = hand.chain(finger);
    let seeds = [[0.7, 0.8, 0.0, 0.0, 0.3], [0.3, 1.0, 0.0, 0.5, 0.3], [1.0, 0.6, 0.0, -0.5, 0.3]];
    // A reached target beats any miss; among reached, the better pointing; among misses, the nearer.
    let score = |remaining: f64, alignment: f64| if remaining < 1e-4 { 10.0 + alignment } else { -remaining };
    let mut best: Option<([f64; JOINTS], f64, f64)> = None;
    for seed in seeds {
        let mut start = *q;
        start[finger.joint_range()].copy_from_slice(&seed[..finger.joint_range().len()]);
        let (posed, _, _) = chain.solve_tip_pose(&start, tip, pointing, THUMB_POINTING_WEIGHT_M, 300);
        let (solved, remaining) = chain.solve_tip_position(&posed, tip, 200);
        let alignment = (chain.forward(&solved).tip().rotation * nalgebra::Vector3::z()).dot(pointing);
        if best.is_none_or(|(_, r, a)| score(remaining, alignment) > score(r, a)) {
            best = Some((solved, remaining, alignment));
        }
    }
    let (solved, remaining, _) = best.expect("at least one seed");
    (solved, remaining)
}

/// Where each fingertip touches an object of `half_width_m` in the pre-grasp posture closed
/// to zero clearance: for tests and benchmarks that need a plausible grasp.
pub fn grasp_contacts(hand: &HandModel, q: &[f64; JOINTS]) -> [Point3<f64>; FINGERS] {
    let axis = grasp_axis_palm();
    std::array::from_fn(|i| {
        let chain = &hand.chains[i];
        let side = if i == 0 { -1.0 } else { 1.0 };
        chain.tip_centre(q) - axis * (side * chain.tip_radius_m)
    })
}
