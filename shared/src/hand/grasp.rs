//! The pre-grasp: where the fingertips wait before they close on an object. Scenario
//! knowledge (the simulator knows the object's thickness); the controller never calls this.

use super::model::{Finger, GRASP_CENTRE_PALM, HandModel, grasp_axis_palm};
use crate::frames::{FINGERS, JOINTS};
use nalgebra::Point3;

/// Palm-x position of each fingertip in the pre-grasp: the fingertip spheres (2 cm across)
/// clear each other.
pub const TIP_SPREAD_X_M: [f64; FINGERS] = [0.013, 0.035, 0.011, -0.013];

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
pub fn pregrasp_posture(
    hand: &HandModel,
    half_width_m: f64,
    clearance_m: f64,
    name: &str,
) -> Result<[f64; JOINTS], Unreachable> {
    let centre = Point3::from(GRASP_CENTRE_PALM);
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
        let tip = Point3::new(TIP_SPREAD_X_M[finger.index()], centre.y, centre.z) + axis * (side * reach);
        let (solved, remaining) = hand.chain(finger).solve_tip_position(&q, &tip, 500);
        if remaining > 1e-4 {
            return Err(Unreachable { object: name.to_string(), finger, missing_mm: remaining * 1e3 });
        }
        q[finger.joint_range()].copy_from_slice(&solved[finger.joint_range()]);
    }
    Ok(q)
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
