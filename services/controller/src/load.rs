//! The load the grasp carries, from the sensed force magnitudes, and a force plan that
//! carries it.
//!
//! The paper's planner plans forces that sum to zero. A weight along the contact normals then
//! has nothing planned against it: each finger's force loop drives its force back to the plan,
//! which it cannot do while the weight presses on one side, so its integral winds up against
//! the position branch and the object sags until the two balance. With the force branch's
//! rigid motion removed (`internal_motion.rs`), the position branch carries the weight, and the
//! squeeze alone is what the force loop keeps: the side the weight presses on then carries
//! more than its plan, the other side less, down to nothing for a heavy object.
//!
//! The sensed magnitudes along the planned directions sum to the net force the fingers put on
//! the object along them: in a quasi-static hold, the part of the external load (weight, a
//! push) that friction does not carry. Filtered, that is the load estimate; the plan adds to
//! its internal (zero-net) forces the least-norm forces along the planned directions whose sum is
//! the load, and as much internal force again as keeps every finger at or above its unloaded
//! plan. Read along the planned directions, the estimate is exactly what the force loop can
//! match: the loaded plan leaves no force error in equilibrium. (Read along the fingertips'
//! own surface normals, it was measured to run away on spheres, whose normals meet at the
//! centre and not at the contacts' centroid: see docs/design.md.)

use crate::force_planner::ForcePlan;
use inhand_frames::FINGERS;
use nalgebra::{SMatrix, SVector, Vector3};

/// The low-passed net of the sensed forces along the planned directions (N, palm frame).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LoadEstimate {
    net_n: Vector3<f64>,
}

impl LoadEstimate {
    /// The estimate: the net force the fingers are to keep carrying.
    pub fn net_n(&self) -> Vector3<f64> {
        self.net_n
    }

    /// Takes in this cycle's sensed forces of the touching fingers (`None` for the others)
    /// along `directions`, through a first-order filter of `tau_s`, and bounds the estimate's
    /// size by `max_n`.
    pub fn update(
        &mut self,
        forces_n: &[Option<f64>; FINGERS],
        directions: &[Vector3<f64>; FINGERS],
        dt_s: f64,
        tau_s: f64,
        max_n: f64,
    ) {
        let sensed = net_force(forces_n, directions);
        let weight = if tau_s <= 0.0 { 1.0 } else { dt_s / (tau_s + dt_s) };
        self.net_n += (sensed - self.net_n) * weight;
        let size = self.net_n.norm();
        if size > max_n {
            self.net_n *= max_n / size;
        }
    }
}

/// Σ fᵢ·f̂ᵢ over the touching fingers.
pub fn net_force(forces_n: &[Option<f64>; FINGERS], directions: &[Vector3<f64>; FINGERS]) -> Vector3<f64> {
    (0..FINGERS).filter_map(|i| forces_n[i].filter(|f| f.is_finite()).map(|f| directions[i] * f)).sum()
}

/// Singular values of the directions below this share of the largest count as not spanned.
const SPAN_CUTOFF: f64 = 0.25;

/// `plan` (zero net force) with `load_n` carried by the fingers in `used`: the least-norm
/// magnitudes along the plan's directions whose sum is the load (its part in their span),
/// plus the plan's own internal forces scaled up until no used finger is below its planned
/// magnitude. Fingers not in `used` keep their plan. A plan that cannot be made (directions
/// that do not span, non-finite input) is returned unchanged.
pub fn carry(plan: &ForcePlan, used: &[bool; FINGERS], load_n: &Vector3<f64>) -> ForcePlan {
    let columns: [Vector3<f64>; FINGERS] =
        std::array::from_fn(|i| if used[i] { plan.directions[i] } else { Vector3::zeros() });
    let f_hat = SMatrix::<f64, 3, FINGERS>::from_columns(&columns);
    let Some(svd) = f_hat.try_svd(true, true, 1e-14, 200) else {
        return *plan;
    };
    let (u, v_t, sigma) = (svd.u.expect("requested U"), svd.v_t.expect("requested V^T"), svd.singular_values);
    // The pseudo-inverse over the directions the plan's directions span well: pushing along a
    // weakly spanned one (the fingers' row seen from a thumb in line with it) would take
    // forces of many times the load, which friction carries better.
    let cutoff = SPAN_CUTOFF * sigma.max();
    let mut extra = SVector::<f64, FINGERS>::zeros();
    for k in (0..sigma.len()).filter(|&k| sigma[k] > cutoff && sigma[k] > 1e-12) {
        extra += v_t.row(k).transpose() * (u.column(k).dot(load_n) / sigma[k]);
    }
    if !extra.iter().all(|f| f.is_finite()) {
        return *plan;
    }
    // How much more internal force keeps every used finger at or above its plan.
    let mut raise: f64 = 0.0;
    for i in (0..FINGERS).filter(|&i| used[i] && plan.magnitudes_n[i] > 0.0) {
        raise = raise.max(-extra[i] / plan.magnitudes_n[i]);
    }
    let mut carried = *plan;
    for i in (0..FINGERS).filter(|&i| used[i]) {
        carried.magnitudes_n[i] = plan.magnitudes_n[i] * (1.0 + raise) + extra[i];
    }
    carried
}

#[cfg(test)]
mod tests {
    //! The carried plan's net force is the load (its part the directions can push), no finger
    //! falls below its unloaded plan, and the estimate sums the sensed forces along the
    //! planned directions, filtered and bounded.
    use super::*;
    use crate::force_planner::plan_forces;
    use nalgebra::Point3;

    /// The thumb opposing three fingertips, roughly as the hand grasps a cylinder.
    fn grasp() -> [Point3<f64>; FINGERS] {
        [
            Point3::new(0.013, -0.062, 0.085),
            Point3::new(0.030, -0.038, 0.126),
            Point3::new(0.011, -0.036, 0.128),
            Point3::new(-0.008, -0.039, 0.125),
        ]
    }

    fn net(plan: &ForcePlan) -> Vector3<f64> {
        (0..FINGERS).map(|i| plan.directions[i] * plan.magnitudes_n[i]).sum()
    }

    #[test]
    fn the_carried_plan_sums_to_the_load_and_keeps_every_finger_at_its_plan() {
        // Along the grasp axis both ways; any way on contacts at a tetrahedron's corners, whose
        // directions span space evenly.
        let points = grasp();
        let spatial = [[1.0, 1.0, 1.0], [1.0, -1.0, -1.0], [-1.0, 1.0, -1.0], [-1.0, -1.0, 1.0]]
            .map(|p| Point3::from(Vector3::from(p) * 0.02));
        let axis = (points[2] - points[0]).normalize();
        let cases = [(points, axis * 1.5), (points, -axis * 1.5), (spatial, Vector3::new(0.4, 0.0, 0.3))];
        for (points, load) in cases {
            let plan = plan_forces(&points, &[true; FINGERS], 1.0, 0.0).unwrap();
            let carried = carry(&plan, &[true; FINGERS], &load);
            // Within a percent: the near-coplanar grasp's weak direction is left to friction.
            let residual = net(&carried) - load;
            assert!(residual.norm() < 0.01 * load.norm(), "load {load}: net {}", net(&carried));
            for i in 0..FINGERS {
                assert!(carried.magnitudes_n[i] >= plan.magnitudes_n[i] - 1e-12, "finger {i}");
            }
            // Some finger carries more than its plan.
            assert!((0..FINGERS).any(|i| carried.magnitudes_n[i] > plan.magnitudes_n[i] + 0.1));
        }
        // No load: the plan as it was.
        let plan = plan_forces(&points, &[true; FINGERS], 1.0, 0.0).unwrap();
        let same = carry(&plan, &[true; FINGERS], &Vector3::zeros());
        assert!((0..FINGERS).all(|i| (same.magnitudes_n[i] - plan.magnitudes_n[i]).abs() < 1e-12));
    }

    #[test]
    fn a_load_the_directions_cannot_push_is_left_to_friction() {
        // Thumb and one finger: their directions lie on one line; a load across it has no
        // part they can push, one along it is carried whole.
        let points = grasp();
        let used = [true, false, true, false];
        let plan = plan_forces(&points, &used, 1.0, 0.0).unwrap();
        let line = plan.directions[0];
        let across = line.cross(&Vector3::x()).normalize();
        let carried = carry(&plan, &used, &(across * 2.0 + line * 0.5));
        assert!((net(&carried) - line * 0.5).norm() < 1e-9, "{}", net(&carried));
        assert_eq!((carried.magnitudes_n[1], carried.magnitudes_n[3]), (0.0, 0.0));
    }

    #[test]
    fn the_estimate_reads_the_sensed_forces_along_the_directions_and_is_bounded() {
        // The thumb pushing up with 2 N, a finger down with 0.5 N: net 1.5 N up.
        let directions = [Vector3::y(), -Vector3::y(), Vector3::zeros(), Vector3::zeros()];
        let forces = [Some(2.0), Some(0.5), None, None];
        let net = net_force(&forces, &directions);
        assert!((net - Vector3::new(0.0, 1.5, 0.0)).norm() < 1e-12, "{net}");
        let mut estimate = LoadEstimate::default();
        for _ in 0..1000 {
            estimate.update(&forces, &directions, 0.001, 0.02, 10.0);
        }
        assert!((estimate.net_n() - net).norm() < 1e-9);
        // One cycle of a first-order filter moves a twenty-first of the way at τ = 20 dt.
        let mut first = LoadEstimate::default();
        first.update(&forces, &directions, 0.001, 0.02, 10.0);
        assert!((first.net_n().y - 1.5 / 21.0).abs() < 1e-12);
        let mut bounded = LoadEstimate::default();
        bounded.update(&forces, &directions, 0.001, 0.0, 1.0);
        assert!((bounded.net_n().norm() - 1.0).abs() < 1e-12);
    }
}
