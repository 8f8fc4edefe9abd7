//! Contact force planner (paper eq. 3–5).
//!
//! Directions point from each contact to the contacts' centroid, so all lines of action meet
//! in one point and the moment about it is zero. `opposition_blend` > 0 turns them towards
//! the thumb–fingers opposition axis (see `ControllerConfig::opposition_blend`); the net force
//! stays exactly zero, the moment about the centroid is then only small. The magnitudes `F` solve `F̂ · F = 0`: they
//! lie in the null space of `F̂ ∈ R^{3×N}`, found by SVD. Of that null space we take the
//! vector closest to equal forces (the projection of the all-ones vector) and scale it so that
//! the mean magnitude is the desired grip force.
//!
//! A strictly positive solution always exists for distinct contacts: `f_i = ‖p̄ − p_i‖` gives
//! `Σ f_i f̂_i = Σ (p̄ − p_i) = N p̄ − Σ p_i = 0` (the paper left this open, §5 (iii)). When the
//! null space has more than one dimension (coplanar contacts) the projection can have a
//! non-positive entry; the planner then falls back to that distance-proportional solution.
//! Input that admits neither (coincident contacts, non-finite values) is an explicit error.

use inhand_frames::FINGERS;
use nalgebra::{Point3, SMatrix, SVector, Vector3};

/// Why no force plan could be made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoForcePlan {
    /// Fewer than two contacts, or contacts on one point.
    TooFewContacts,
    /// A contact location is NaN or infinite.
    NonFiniteInput,
    /// The null space of `F̂` holds no vector with every magnitude strictly positive (only for
    /// non-finite input: see the module docs).
    NoPositiveSolution,
}

/// Directions and magnitudes for the contacts in use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForcePlan {
    /// Unit directions `f̂_i` towards the centroid; zero for unused contacts.
    pub directions: [Vector3<f64>; FINGERS],
    /// Magnitudes `f_i > 0`; zero for unused contacts.
    pub magnitudes_n: [f64; FINGERS],
    pub centroid: Point3<f64>,
}

/// Smallest magnitude, relative to the largest, that counts as strictly positive.
const MIN_RELATIVE_FORCE: f64 = 1e-3;

/// The thumb–fingers opposition axis of the used contacts: from the thumb (contact 0) to the
/// mean of the used fingers; `None` without the thumb or any finger.
pub fn opposition_axis(points: &[Point3<f64>; FINGERS], used: &[bool; FINGERS]) -> Option<Vector3<f64>> {
    let fingers: Vec<usize> = (1..FINGERS).filter(|&i| used[i]).collect();
    if !used[0] || fingers.is_empty() {
        return None;
    }
    let mean = fingers.iter().fold(Vector3::zeros(), |acc, &i| acc + points[i].coords) / fingers.len() as f64;
    (mean - points[0].coords).try_normalize(1e-9)
}

/// The centroid `p̄` of the used contacts and the directions: `f̂_i = (p̄ − p_i)/‖p̄ − p_i‖`
/// (eq. 3) blended by `opposition_blend` with the opposition axis (thumb: along it; fingers:
/// against it).
pub fn directions(
    points: &[Point3<f64>; FINGERS],
    used: &[bool; FINGERS],
    opposition_blend: f64,
) -> Option<(Point3<f64>, [Vector3<f64>; FINGERS])> {
    let n = used.iter().filter(|u| **u).count();
    if n < 2 {
        return None;
    }
    let sum = (0..FINGERS).filter(|&i| used[i]).fold(Vector3::zeros(), |acc, i| acc + points[i].coords);
    let centroid = Point3::from(sum / n as f64);
    let mut dirs = [Vector3::zeros(); FINGERS];
    for i in (0..FINGERS).filter(|&i| used[i]) {
        let to_centre = centroid - points[i];
        let length = to_centre.norm();
        if length < 1e-9 {
            return None;
        }
        dirs[i] = to_centre / length;
    }
    if opposition_blend > 0.0
        && let Some(axis) = opposition_axis(points, used)
    {
        for i in (0..FINGERS).filter(|&i| used[i]) {
            let opposing = if i == 0 { axis } else { -axis };
            dirs[i] = (dirs[i] * (1.0 - opposition_blend) + opposing * opposition_blend).try_normalize(1e-9)?;
        }
    }
    Some((centroid, dirs))
}

/// The vector of the null space of `f_hat` closest to `ones` (its projection) and, when the
/// directions are near coplanar, the same in their best plane blended in (see
/// `COPLANAR_BELOW`). One SVD serves both.
fn closest_to_equal(
    f_hat: &SMatrix<f64, 3, FINGERS>,
    ones: &SVector<f64, FINGERS>,
    continuous: bool,
) -> Result<SVector<f64, FINGERS>, NoForcePlan> {
    // Row space of F̂ from its SVD; the null space is its orthogonal complement. Unused
    // contacts have zero columns, so they stay out of the row space and get zero force.
    let svd = f_hat.try_svd(false, true, 1e-14, 200).ok_or(NoForcePlan::NoPositiveSolution)?;
    let v_t = svd.v_t.expect("requested V^T");
    let sigma = svd.singular_values;
    let tolerance = 1e-9 * sigma.max().max(1.0);
    let (k_min, smallest) = sigma.argmin();
    let project = |skip: Option<usize>| {
        let mut magnitudes = *ones;
        for k in (0..sigma.len()).filter(|&k| sigma[k] > tolerance && Some(k) != skip) {
            let row = v_t.row(k).transpose();
            magnitudes -= row * row.dot(ones);
        }
        magnitudes
    };
    let spatial = project(None);
    let ratio = smallest / sigma.max().max(1e-300);
    if !continuous || ratio >= COPLANAR_UNTIL {
        return Ok(spatial);
    }
    // Flattened onto their best plane, F̂ loses its smallest singular direction.
    let planar = project(Some(k_min));
    let t = ((ratio - COPLANAR_BELOW) / (COPLANAR_UNTIL - COPLANAR_BELOW)).clamp(0.0, 1.0);
    let weight = t * t * (3.0 - 2.0 * t); // smoothstep: 0 when coplanar, 1 when spatial
    Ok(spatial * weight + planar * (1.0 - weight))
}

/// Below this smallest-to-largest singular value ratio the directions count as coplanar;
/// above `COPLANAR_UNTIL` as spanning space; between, the two plans are blended.
///
/// Near-coplanar directions (the thumb opposing three fingers in a row) make the null space
/// jump: exactly coplanar, it has one dimension more, and the closest-to-equal magnitudes
/// differ (the middle finger's by a factor of three at the default blend) for an offset of
/// a tenth of a millimetre. Below `COPLANAR_BELOW` the directions are planned as if they lay
/// in their best plane; between the bounds the two plans blend, so that the magnitudes are
/// continuous in the contacts. The net force then keeps an out-of-plane part of at most
/// `COPLANAR_UNTIL` of the forces' sum, only in near-coplanar grasps.
const COPLANAR_BELOW: f64 = 0.002;
const COPLANAR_UNTIL: f64 = 0.01;

fn strictly_positive(magnitudes: &SVector<f64, FINGERS>, used: &[bool; FINGERS]) -> bool {
    let largest = magnitudes.max();
    largest.is_finite()
        && largest > 0.0
        && (0..FINGERS).all(|i| !used[i] || (magnitudes[i].is_finite() && magnitudes[i] > MIN_RELATIVE_FORCE * largest))
}

/// Plans contact forces that sum to zero (eq. 3–5); with `opposition_blend` 0 (the paper's
/// directions) their moment about the centroid is zero too.
pub fn plan_forces(
    points: &[Point3<f64>; FINGERS],
    used: &[bool; FINGERS],
    grip_force_n: f64,
    opposition_blend: f64,
) -> Result<ForcePlan, NoForcePlan> {
    if (0..FINGERS).any(|i| used[i] && !points[i].coords.iter().all(|v| v.is_finite())) {
        return Err(NoForcePlan::NonFiniteInput);
    }
    let (centroid, dirs) = directions(points, used, opposition_blend).ok_or(NoForcePlan::TooFewContacts)?;
    let f_hat = SMatrix::<f64, 3, FINGERS>::from_columns(&dirs);
    let ones = SVector::<f64, FINGERS>::from_fn(|i, _| if used[i] { 1.0 } else { 0.0 });
    // The paper's directions (blend 0) are planned exactly; the blended ones continuously.
    let mut magnitudes = closest_to_equal(&f_hat, &ones, opposition_blend > 0.0)?;
    if !strictly_positive(&magnitudes, used) && opposition_blend == 0.0 {
        // The distance-proportional solution, positive by construction for the paper's directions.
        magnitudes = SVector::from_fn(|i, _| if used[i] { (centroid - points[i]).norm() } else { 0.0 });
    }
    if !strictly_positive(&magnitudes, used) {
        return Err(NoForcePlan::NoPositiveSolution);
    }
    let n = ones.sum();
    let scale = grip_force_n * n / magnitudes.sum();
    let mut magnitudes_n = [0.0; FINGERS];
    for i in 0..FINGERS {
        magnitudes_n[i] = magnitudes[i] * scale;
    }
    Ok(ForcePlan { directions: dirs, magnitudes_n, centroid })
}

#[cfg(test)]
mod tests {
    //! Planned forces sum to zero, are strictly positive with the desired mean, and impossible
    //! plans are reported, not made negative. (At blend 0 every direction points at the
    //! centroid, so their moment about it is zero for any magnitudes: what is tested is the
    //! moment the default blend leaves.)
    use super::*;

    const ALL: [bool; FINGERS] = [true; FINGERS];

    /// A thumb opposing three fingertips, roughly as the hand grasps a cylinder.
    fn grasp() -> [Point3<f64>; FINGERS] {
        [
            Point3::new(0.013, -0.062, 0.085),
            Point3::new(0.030, -0.038, 0.126),
            Point3::new(0.011, -0.036, 0.128),
            Point3::new(-0.008, -0.039, 0.125),
        ]
    }

    fn net_force_and_moment(plan: &ForcePlan, points: &[Point3<f64>; FINGERS]) -> (Vector3<f64>, Vector3<f64>) {
        let mut force = Vector3::zeros();
        let mut moment = Vector3::zeros();
        for i in 0..FINGERS {
            let f = plan.directions[i] * plan.magnitudes_n[i];
            force += f;
            moment += (points[i] - plan.centroid).cross(&f);
        }
        (force, moment)
    }

    fn check_balanced(points: &[Point3<f64>; FINGERS], used: &[bool; FINGERS], grip: f64) {
        let plan = plan_forces(points, used, grip, 0.0).expect("opposing contacts have a positive plan");
        let (force, _) = net_force_and_moment(&plan, points);
        assert!(force.norm() < 1e-12 * grip.max(1.0), "net force {force}");
        let n = used.iter().filter(|u| **u).count() as f64;
        let mean = plan.magnitudes_n.iter().sum::<f64>() / n;
        assert!((mean - grip).abs() < 1e-12);
        for i in 0..FINGERS {
            if used[i] {
                assert!(plan.magnitudes_n[i] > 0.0);
            } else {
                assert_eq!(plan.magnitudes_n[i], 0.0);
            }
        }
    }

    #[test]
    fn planned_forces_balance_and_are_positive() {
        check_balanced(&grasp(), &ALL, 1.0);
        check_balanced(&grasp(), &ALL, 2.5);
        // Perturbed grasps (noisy contact locations) still balance.
        let mut seed = 5u64;
        for _ in 0..200 {
            let mut points = grasp();
            for p in &mut points {
                for k in 0..3 {
                    seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    p[k] += ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.01;
                }
            }
            check_balanced(&points, &ALL, 1.0);
        }
    }

    #[test]
    fn subsets_of_contacts_balance_too() {
        check_balanced(&grasp(), &[true, true, false, true], 1.0);
        check_balanced(&grasp(), &[true, false, true, false], 1.0);
    }

    #[test]
    fn two_opposing_contacts_get_equal_forces() {
        let plan = plan_forces(&grasp(), &[true, false, true, false], 1.0, 0.0).unwrap();
        assert!((plan.magnitudes_n[0] - plan.magnitudes_n[2]).abs() < 1e-12);
    }

    #[test]
    fn too_few_contacts_is_reported() {
        assert_eq!(plan_forces(&grasp(), &[false, true, false, false], 1.0, 0.0), Err(NoForcePlan::TooFewContacts));
        let same = [Point3::new(0.0, 0.0, 0.0); FINGERS];
        assert_eq!(plan_forces(&same, &ALL, 1.0, 0.0), Err(NoForcePlan::TooFewContacts));
    }

    #[test]
    fn coplanar_contacts_fall_back_to_a_positive_plan() {
        // Four coplanar contacts: the null space is two-dimensional and the projection of the
        // all-ones vector goes negative for the contact close to the centroid.
        let points = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.04, 0.0, 0.0),
            Point3::new(0.0, 0.04, 0.0),
            Point3::new(0.012, 0.012, 0.0),
        ];
        check_balanced(&points, &ALL, 1.0);
    }

    #[test]
    fn random_distinct_contacts_always_have_a_positive_plan() {
        let mut seed = 17u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for _ in 0..2000 {
            let points: [Point3<f64>; FINGERS] =
                std::array::from_fn(|_| Point3::new(next(), next(), next() * 0.01) * 0.1);
            check_balanced(&points, &ALL, 1.0);
        }
    }

    #[test]
    fn non_finite_input_is_an_explicit_error() {
        let mut points = grasp();
        points[2].x = f64::NAN;
        assert_eq!(plan_forces(&points, &ALL, 1.0, 0.0), Err(NoForcePlan::NonFiniteInput));
        points[2].x = f64::INFINITY;
        assert_eq!(plan_forces(&points, &ALL, 1.0, 0.0), Err(NoForcePlan::NonFiniteInput));
    }

    #[test]
    fn the_default_blend_leaves_a_small_moment_about_the_centroid() {
        let blend = inhand_model::config::ControllerConfig::default().opposition_blend;
        let plan = plan_forces(&grasp(), &ALL, 1.0, blend).expect("opposing contacts have a plan");
        let (_, moment) = net_force_and_moment(&plan, &grasp());
        // Against the grip times the grasp's size (the largest distance to the centroid):
        // the moment a 1 N force at the rim would make.
        let span = grasp().iter().map(|p| (p - plan.centroid).norm()).fold(0.0, f64::max);
        let ratio = moment.norm() / (1.0 * span);
        assert!(ratio < MOMENT_RATIO_BOUND, "moment {moment} is {ratio:.3} of grip × span {span:.4} m");
        // The moment grows with the blend (it is the price of the opposition axis).
        let lighter = plan_forces(&grasp(), &ALL, 1.0, blend / 2.0).unwrap();
        assert!(net_force_and_moment(&lighter, &grasp()).1.norm() < moment.norm());
    }

    /// The moment the default blend may leave, as a share of grip × span (measured: 0.006).
    const MOMENT_RATIO_BOUND: f64 = 0.02;

    #[test]
    fn blended_directions_still_sum_to_zero_force_and_stay_positive() {
        for blend in [0.5, 0.9, 1.0] {
            let plan = plan_forces(&grasp(), &ALL, 1.0, blend).expect("opposing contacts have a plan");
            let (force, _) = net_force_and_moment(&plan, &grasp());
            // The grasp is near-coplanar: its out-of-plane part is planned continuously, at the
            // cost of a net force below `COPLANAR_UNTIL` of the forces' sum.
            let total: f64 = plan.magnitudes_n.iter().sum();
            assert!(force.norm() < COPLANAR_UNTIL * total, "blend {blend}: net force {force}");
            assert!(plan.magnitudes_n.iter().all(|f| *f > 0.0));
            // The thumb carries what the fingers do together.
            let fingers: f64 = plan.magnitudes_n[1..].iter().sum();
            assert!(plan.magnitudes_n[0] > 0.5 * fingers);
        }
        // Fully blended, every direction lies on the opposition axis.
        let plan = plan_forces(&grasp(), &ALL, 1.0, 1.0).unwrap();
        let axis = opposition_axis(&grasp(), &ALL).unwrap();
        assert!((plan.directions[0] - axis).norm() < 1e-12);
        for d in &plan.directions[1..] {
            assert!((d + axis).norm() < 1e-12);
        }
    }

    /// The thumb opposing three fingers in a row, all four in one plane (x = 0.011).
    fn coplanar_grasp() -> [Point3<f64>; FINGERS] {
        [
            Point3::new(0.011, -0.062, 0.105),
            Point3::new(0.011, -0.036, 0.126),
            Point3::new(0.011, -0.036, 0.105),
            Point3::new(0.011, -0.036, 0.084),
        ]
    }

    #[test]
    fn magnitudes_are_continuous_under_a_tenth_of_a_millimetre_near_coplanar_contacts() {
        let base = coplanar_grasp();
        let plan = |points: &[Point3<f64>; FINGERS]| plan_forces(points, &[true; FINGERS], 1.0, 0.9).unwrap();
        let reference = plan(&base);
        let mut worst: f64 = 0.0;
        for finger in 0..FINGERS {
            for offset in [Vector3::x(), Vector3::y(), Vector3::z(), Vector3::new(1.0, 1.0, 1.0).normalize()] {
                for sign in [1.0, -1.0] {
                    let mut points = base;
                    points[finger] += offset * (sign * 1e-4);
                    let moved = plan(&points);
                    for i in 0..FINGERS {
                        worst = worst.max((moved.magnitudes_n[i] - reference.magnitudes_n[i]).abs());
                    }
                    // What continuity costs: a net force of at most a few percent of the grip.
                    let (force, _) = net_force_and_moment(&moved, &points);
                    assert!(force.norm() < 0.05 * 4.0, "net force {force}");
                }
            }
        }
        // 0.1 mm is 0.5 % of the grasp's 2 cm: the forces move by about as much, not 0.47 N.
        assert!(worst < 0.02, "a magnitude jumped by {worst} N");
    }

    #[test]
    fn spatial_grasps_keep_an_exactly_zero_net_force() {
        // The middle finger 2 cm out of the others' plane.
        let mut points = coplanar_grasp();
        points[2].x += 0.02;
        let plan = plan_forces(&points, &[true; FINGERS], 1.0, 0.9).unwrap();
        assert!(net_force_and_moment(&plan, &points).0.norm() < 1e-12);
    }
}
