//! The hand model's kinematics: forward kinematics matches hand-computed poses, the contact
//! point Jacobian matches finite differences, and damped-least-squares IK reaches reachable
//! targets while never leaving joint limits.

use inhand_frames::JOINTS;
use inhand_model::hand::{Finger, HandModel, palm_in_world};
use nalgebra::{Point3, Vector3};

fn close(a: Point3<f64>, b: Point3<f64>) -> bool {
    (a - b).norm() < 1e-9
}

/// A tiny deterministic generator so tests need no RNG crate.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// A configuration inside the limits, with each finger's J1 = J2 as the coupling demands.
    fn configuration(&mut self, hand: &HandModel, margin: f64) -> [f64; JOINTS] {
        let mut q = [0.0; JOINTS];
        for chain in &hand.chains {
            for dof in &chain.dofs {
                let (lo, hi) = (dof.lower_rad + margin, dof.upper_rad - margin);
                let v = lo + self.next() * (hi - lo);
                for &k in &dof.joints {
                    q[chain.joints[k].index] = v;
                }
            }
        }
        q
    }
}

#[test]
fn forward_kinematics_matches_hand_computed_poses() {
    let hand = HandModel::shadow();
    let first = hand.chain(Finger::First);
    let mut q = [0.0; JOINTS];
    // Straight finger: knuckle + proximal 45 mm + middle 25 mm + tip centre 16 mm along z.
    assert!(close(first.tip_centre(&q), Point3::new(0.033, 0.0, 0.181)));
    // Proximal flexed 90°: the finger points along −y (towards the palm's front).
    q[6] = std::f64::consts::FRAC_PI_2;
    assert!(close(first.tip_centre(&q), Point3::new(0.033, -0.086, 0.095)));
    // All three flexed 90°: proximal along −y, middle back down −z, distal along +y.
    q[7] = std::f64::consts::FRAC_PI_2;
    q[8] = std::f64::consts::FRAC_PI_2;
    assert!(close(first.tip_centre(&q), Point3::new(0.033, -0.029, 0.070)));

    // Middle finger abducted 0.3 rad about −y tilts towards −x.
    let mut q = [0.0; JOINTS];
    q[9] = 0.3;
    let expected = Point3::new(0.011 - 0.086 * 0.3f64.sin(), 0.0, 0.099 + 0.086 * 0.3f64.cos());
    assert!(close(hand.chain(Finger::Middle).tip_centre(&q), expected));

    // Thumb straight: 87.5 mm along the base's z axis, which is tilted 45° about y.
    let q = [0.0; JOINTS];
    let d = 0.0875 * std::f64::consts::FRAC_1_SQRT_2;
    // (The URDF gives 45° to six decimals, hence the looser tolerance.)
    let thumb = hand.chain(Finger::Thumb).tip_centre(&q);
    assert!((thumb - Point3::new(0.034 + d, -0.0085, 0.029 + d)).norm() < 1e-7, "{thumb}");
}

#[test]
fn point_jacobian_matches_finite_differences() {
    let hand = HandModel::shadow();
    let mut rng = Lcg(7);
    for _ in 0..20 {
        let q = rng.configuration(&hand, 0.05);
        for chain in &hand.chains {
            // A point on the fingertip's surface, fixed to the tip link.
            let local = chain.tip_centre + Vector3::new(0.003, -0.008, 0.004);
            let point = chain.forward(&q).tip() * local;
            let jac = chain.point_jacobian(&q, &point);
            for (d, dof) in chain.dofs.iter().enumerate() {
                let eps = 1e-6;
                let moved = |sign: f64| {
                    let mut qq = q;
                    for &k in &dof.joints {
                        qq[chain.joints[k].index] += sign * eps;
                    }
                    chain.forward(&qq).tip() * local
                };
                let numeric = (moved(1.0) - moved(-1.0)) / (2.0 * eps);
                let analytic = jac.column(d).into_owned();
                assert!((numeric - analytic).norm() < 1e-7, "{:?} dof {d}: {numeric} vs {analytic}", chain.finger);
            }
            for d in chain.dofs.len()..jac.ncols() {
                assert_eq!(jac.column(d).norm(), 0.0);
            }
        }
    }
}

#[test]
fn inverse_kinematics_reaches_reachable_targets() {
    let hand = HandModel::shadow();
    let mut rng = Lcg(11);
    for _ in 0..20 {
        let goal = rng.configuration(&hand, 0.15);
        let start = rng.configuration(&hand, 0.15);
        for chain in &hand.chains {
            let target = chain.tip_centre(&goal);
            let (q, remaining) = chain.solve_tip_position(&start, &target, 500);
            assert!(remaining < 1e-5, "{:?} stopped {remaining} m short", chain.finger);
            assert!((chain.tip_centre(&q) - target).norm() < 1e-5);
        }
    }
}

#[test]
fn inverse_kinematics_stops_at_joint_limits() {
    let hand = HandModel::shadow();
    let limits = hand.joint_limits();
    let mut rng = Lcg(3);
    for _ in 0..10 {
        let start = rng.configuration(&hand, 0.1);
        for chain in &hand.chains {
            // A target far out of reach: the finger stretches as far as its limits allow.
            let target = Point3::new(0.0, 0.5, 0.5);
            let (q, remaining) = chain.solve_tip_position(&start, &target, 300);
            assert!(remaining > 0.3);
            for j in &chain.joints {
                let (lo, hi) = limits[j.index];
                assert!(
                    q[j.index] >= lo - 1e-12 && q[j.index] <= hi + 1e-12,
                    "{} left its limits: {}",
                    j.name,
                    q[j.index]
                );
            }
            // One large step from the limit reports that a limit cut it short.
            let tip = chain.tip_centre(&q);
            let step = chain.ik_step(&q, &tip, &((target - tip) * 0.1), 1e-3);
            assert!(step.limited, "{:?}", chain.finger);
            for (index, value) in step.targets {
                assert!(value >= limits[index].0 && value <= limits[index].1);
            }
        }
    }
}

#[test]
fn coupled_joints_get_equal_targets() {
    let hand = HandModel::shadow();
    let mut q = [0.0; JOINTS];
    q[7] = 0.4;
    q[8] = 0.6; // the simulator's joints need not be exactly equal
    let chain = hand.chain(Finger::First);
    let tip = chain.tip_centre(&q);
    let step = chain.ik_step(&q, &tip, &Vector3::new(0.0, -0.002, -0.001), 1e-3);
    let target = |i: usize| step.targets.iter().find(|(k, _)| *k == i).unwrap().1;
    assert_eq!(target(7), target(8));
}

#[test]
fn the_palm_mount_puts_the_grasp_axis_on_world_y() {
    let mount = palm_in_world();
    let centre = Point3::from(inhand_model::hand::GRASP_CENTRE_PALM);
    assert!((mount * centre).coords.norm() < 1e-12, "the grasp centre is the world origin");
    let axis = mount * inhand_model::hand::grasp_axis_palm();
    assert!((axis - Vector3::y()).norm() < 1e-12);
    assert!((mount * Vector3::x() - Vector3::z()).norm() < 1e-12, "finger spread along world z");
}

#[test]
fn malformed_urdf_is_a_one_line_error_naming_the_file() {
    let broken = inhand_model::hand::HAND_URDF.replace("</robot>", "");
    let err = HandModel::from_urdf_str(&broken, "broken.urdf").unwrap_err().to_string();
    assert!(err.contains("broken.urdf") && !err.contains('\n'), "{err}");

    let renamed = inhand_model::hand::HAND_URDF.replace("\"FFJ3\"", "\"FFJ9\"");
    let err = HandModel::from_urdf_str(&renamed, "renamed.urdf").unwrap_err().to_string();
    assert!(err.contains("FFJ9") && err.contains("FFJ3"), "{err}");

    let err = HandModel::from_urdf_file(std::path::Path::new("/nonexistent/hand.urdf")).unwrap_err().to_string();
    assert!(err.contains("/nonexistent/hand.urdf"), "{err}");
}

#[test]
fn the_shipped_urdf_file_matches_the_embedded_one() {
    let from_file = HandModel::from_urdf_file(std::path::Path::new(inhand_model::hand::HAND_URDF_PATH)).unwrap();
    assert_eq!(from_file.joint_limits(), HandModel::shadow().joint_limits());
}

/// A thumb posture a cylinder's translation left the thumb in (rapier, 100 Hz fingertips):
/// its contact point cannot be moved one way at all, so the damped least squares ignored
/// that part of every step and the object stayed 0.5 mm off its target.
const SINGULAR_THUMB: [f64; 5] = [1.013694, 1.146080, 0.0000294, -0.140681, 0.261407];
#[test]
fn the_mobility_gradient_matches_finite_differences() {
    let hand = HandModel::shadow();
    let mut rng = Lcg(11);
    for _ in 0..20 {
        let q = rng.configuration(&hand, 0.05);
        for chain in &hand.chains {
            // A point a little off the fingertip's centre, as a contact is.
            let point = chain.tip_centre(&q) + Vector3::new(0.004, -0.003, 0.005);
            let mobility = chain.point_mobility(&q, &point);
            let analytic = chain.point_mobility_gradient(&q, &point).expect("mobility is not zero here");
            const H: f64 = 1e-6;
            let tip = chain.forward(&q).tip();
            for (d, dof) in chain.dofs.iter().enumerate() {
                let mut moved = q;
                for &k in &dof.joints {
                    moved[chain.joints[k].index] += H;
                }
                let carried = chain.forward(&moved).tip() * tip.inverse() * point;
                let numeric = (chain.point_mobility(&moved, &carried) - mobility) / H;
                assert!(
                    (numeric - analytic[d]).abs() < 1e-6,
                    "{:?} DoF {d}: analytic {} against numeric {numeric}",
                    chain.finger,
                    analytic[d]
                );
            }
        }
    }
}

const SINGULAR_THUMB_CONTACT: [f64; 3] = [0.010471, -0.052866, 0.106195];

#[test]
fn the_mobility_direction_leaves_a_singular_posture_without_moving_the_point() {
    let hand = HandModel::shadow();
    let thumb = hand.chain(Finger::Thumb);
    let mut q = [0.0; JOINTS];
    for (k, joint) in thumb.joints.iter().enumerate() {
        q[joint.index] = SINGULAR_THUMB[k];
    }
    let start = Point3::from(SINGULAR_THUMB_CONTACT);
    assert!(thumb.point_mobility(&q, &start) < 1e-4, "the posture is singular for this point");
    // Steps of at most 0.5 mrad along the direction, the point carried with the fingertip.
    let mut point = start;
    for _ in 0..100 {
        let direction = thumb.mobility_direction(&q, &point, 0.002, 0.02);
        let tip = thumb.forward(&q).tip();
        for (d, dof) in thumb.dofs.iter().enumerate() {
            for &k in &dof.joints {
                q[thumb.joints[k].index] += direction[d] * 5e-4;
            }
        }
        point = thumb.forward(&q).tip() * tip.inverse() * point;
    }
    let mobility = thumb.point_mobility(&q, &point);
    // 0.05 rad of posture: a hundred times the mobility (it grows about linearly, 1 mm/rad
    // per 0.05 rad here), while the point moves 0.02 mm.
    assert!(mobility > 100.0 * 8.7e-6, "mobility {mobility} m/rad after 100 steps");
    assert!((point - start).norm() < 5e-5, "the point moved {} mm", (point - start).norm() * 1e3);
    // A finger without redundancy (three DoFs for a point) gets no direction.
    let first = hand.chain(Finger::First);
    let tip = first.tip_centre(&q);
    assert_eq!(first.mobility_direction(&q, &tip, 0.002, 1.0).norm(), 0.0);
}

#[test]
fn the_pregrasp_puts_the_fingertips_the_asked_spread_apart() {
    use inhand_model::hand::pregrasp_posture_spread;
    let hand = HandModel::shadow();
    // The preset cylinder (14 mm radius, 45 mm half length); fully adducted, the knuckles'
    // spacing, and spread wide.
    for spread in [0.020, 0.022, 0.034] {
        let q = pregrasp_posture_spread(&hand, 0.014, 0.045, 0.008, "cylinder", Some(spread)).unwrap();
        let x = |finger: Finger| hand.chain(finger).tip_centre(&q).x;
        let (first, middle, ring) = (x(Finger::First), x(Finger::Middle), x(Finger::Ring));
        assert!((first - middle - spread).abs() < 1e-4, "spread {spread}: first–middle {}", first - middle);
        assert!((middle - ring - spread).abs() < 1e-4, "spread {spread}: middle–ring {}", middle - ring);
    }
}

/// The cylinder's pre-grasp, its thumb closed onto the object, THJ4 at its upper limit (the
/// pre-grasp leaves it within a few thousandths of it; put exactly there).
fn thumb_at_its_limit() -> (HandModel, [f64; JOINTS], Point3<f64>) {
    let hand = HandModel::shadow();
    let mut q = inhand_model::hand::pregrasp_posture(&hand, 0.014, 0.045, 0.0, "cylinder").unwrap();
    let thumb = hand.chain(Finger::Thumb);
    q[1] = thumb.dofs[1].upper_rad;
    let contact = inhand_model::hand::grasp_contacts(&hand, &q)[0];
    (hand, q, contact)
}

/// Steps of 0.1 mm along each palm axis, both ways.
fn steps_of_a_tenth_of_a_millimetre() -> [Vector3<f64>; 6] {
    [Vector3::x(), -Vector3::x(), Vector3::y(), -Vector3::y(), Vector3::z(), -Vector3::z()].map(|v| v * 1e-4)
}

#[test]
fn a_dof_near_its_limit_hands_the_step_to_the_others_before_it_meets_the_limit() {
    let (hand, mut q, _) = thumb_at_its_limit();
    let thumb = hand.chain(Finger::Thumb);
    q[1] -= 0.01; // 0.01 rad before THJ4's upper limit, inside a 0.15 rad zone
    let contact = inhand_model::hand::grasp_contacts(&hand, &q)[0];
    let jac = thumb.point_jacobian(&q, &contact);
    let base = thumb.dof_values(&q);
    let mut handed = 0;
    for step in steps_of_a_tenth_of_a_millimetre() {
        let (plain, _) = thumb.ik_delta(&jac, &step, 1e-4, &base);
        let (avoiding, _) = thumb.ik_delta_avoiding(&jac, &step, 1e-4, &base, &base, 0.15);
        if plain[1] > 0.0 {
            // Towards the limit: THJ4 moves a small part of what it would.
            assert!(avoiding[1] < 0.2 * plain[1], "THJ4 {} of {}", avoiding[1], plain[1]);
            handed += 1;
        } else {
            // Away from it THJ4 is not held back.
            assert!(avoiding[1] <= 0.0, "THJ4 {} turned towards its limit", avoiding[1]);
        }
        // Either way the contact still moves by the step.
        assert!((jac * avoiding - step).norm() < 0.2 * step.norm(), "the step is lost");
    }
    assert!(handed >= 1, "some step moves THJ4 towards its limit");
    // Without a zone, or outside it, the step is the plain one.
    let step = Vector3::y() * 1e-4;
    assert_eq!(thumb.ik_delta_avoiding(&jac, &step, 1e-4, &base, &base, 0.0), thumb.ik_delta(&jac, &step, 1e-4, &base));
}

#[test]
fn a_reference_along_the_spread_narrows_it() {
    use inhand_model::hand::{MAX_SPREAD_M, MIN_SPREAD_M, finger_spread_m};
    use inhand_model::task::Task;
    for half_length in [0.02, 0.045, 0.105] {
        for task in Task::ALL {
            let spread = finger_spread_m(half_length, task.sweep_along_spread_m());
            assert!((MIN_SPREAD_M..=MAX_SPREAD_M).contains(&spread), "{spread}");
        }
    }
    let long = 0.105;
    let eight = finger_spread_m(long, Task::FigureEight.sweep_along_spread_m());
    assert_eq!(finger_spread_m(long, Task::TranslateY.sweep_along_spread_m()), MAX_SPREAD_M);
    assert!(eight < MAX_SPREAD_M - 0.5 * Task::FigureEight.sweep_along_spread_m(), "{eight}");
}

#[test]
fn a_dof_at_its_limit_hands_its_share_of_the_step_to_the_others() {
    let (hand, q, contact) = thumb_at_its_limit();
    let thumb = hand.chain(Finger::Thumb);
    let jac = thumb.point_jacobian(&q, &contact);
    let base = thumb.dof_values(&q);
    // Every direction of 0.1 mm: THJ4 never passes its limit, and the contact still moves by
    // the step (to first order) where the other DoFs can carry it.
    let mut carried = 0;
    for step in steps_of_a_tenth_of_a_millimetre() {
        let (delta, _) = thumb.ik_delta(&jac, &step, 1e-4, &base);
        assert!(base[1] + delta[1] <= thumb.dofs[1].upper_rad + 1e-12);
        let moved = jac * delta;
        carried += usize::from((moved - step).norm() < 0.2 * step.norm());
    }
    assert!(carried >= 5, "{carried} of 6 directions carried without THJ4");
}

#[test]
fn the_turn_off_the_limits_frees_the_joint_and_holds_the_contact() {
    let (hand, q, contact) = thumb_at_its_limit();
    let thumb = hand.chain(Finger::Thumb);
    let jac = thumb.point_jacobian(&q, &contact);
    let base = thumb.dof_values(&q);
    let turn = thumb.limit_avoidance(&jac, 1e-6, 0.15, &base);
    // THJ4 turns down, off its upper limit, and the contact does not move with it.
    assert!(turn[1] < -0.1, "{turn:?}");
    let moved = jac * turn;
    assert!(moved.norm() < 1e-6 * turn.norm(), "{moved:?}");
    // Far from every limit there is nothing to do; a finger without redundancy never turns.
    let mut mid = q;
    for dof in &thumb.dofs {
        mid[thumb.joints[dof.joints[0]].index] = 0.5 * (dof.lower_rad + dof.upper_rad);
    }
    let mid_jac = thumb.point_jacobian(&mid, &contact);
    assert_eq!(thumb.limit_avoidance(&mid_jac, 1e-6, 0.15, &thumb.dof_values(&mid)).norm(), 0.0);
    let first = hand.chain(Finger::First);
    let first_jac = first.point_jacobian(&q, &first.tip_centre(&q));
    assert_eq!(first.limit_avoidance(&first_jac, 1e-6, 0.15, &first.dof_values(&q)).norm(), 0.0);
}
