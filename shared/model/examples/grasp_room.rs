//! Measures how much room a grasp leaves every joint: for each of the nine default episodes,
//! candidate object places around the nominal one and pre-grasps solved with the joints'
//! ranges shrunk, the smallest joint margin over the task's whole reference (a kinematic
//! estimate: the fingertips carried rigidly with the object, no rolling, no physics).
//! `cargo run --release -p inhand-model --example grasp_room`
//!
//! How: candidate object places around the grasp centre; at each, the pre-grasp is solved with
//! every joint's range shrunk by a margin (the largest of [`MARGINS_RAD`] the fingertips still
//! reach), and the fingertips are carried along the task's reference (the object's motion
//! sampled at [`REFERENCE_SAMPLES`] times), each sample solved by the hand's IK from the last.
//! The place kept is the one whose smallest joint margin over the whole reference is largest.

use inhand_frames::{FINGERS, JOINTS};
use inhand_model::config::TimingConfig;
use inhand_model::hand::{
    GRASP_CENTRE_PALM, HandModel, Unreachable, grasp_axis_palm, object_placement_m, palm_in_world, pregrasp_posture_at,
};
use inhand_model::object::ObjectSpec;
use inhand_model::task::Task;
use nalgebra::{Isometry3, Point3, Vector3};

/// The margins (rad) the pre-grasp is first tried with, largest first.
const MARGINS_RAD: [f64; 6] = [0.3, 0.2, 0.15, 0.1, 0.05, 0.0];
/// Samples of the reference the fingertips are carried along.
const REFERENCE_SAMPLES: usize = 12;
/// Offsets of the object's place from the nominal one (m): along the grasp axis (towards the
/// fingers), across it in the palm's plane, and along the fingers' spread.
const AXIS_OFFSETS_M: [f64; 5] = [0.0, -0.004, 0.004, -0.008, 0.008];
const ACROSS_OFFSETS_M: [f64; 3] = [0.0, -0.005, 0.005];
const SPREAD_OFFSETS_M: [f64; 3] = [0.0, -0.005, 0.005];

/// The chosen grasp.
#[derive(Debug, Clone, PartialEq)]
struct GraspWithRoom {
    /// The object's centre in the palm frame.
    centre_palm: Point3<f64>,
    /// The pre-grasp posture.
    posture: [f64; JOINTS],
    /// The smallest distance of any joint to a limit over the pre-grasp and the reference (rad).
    min_margin_rad: f64,
}

/// The hand with every DoF's range shrunk by `margin_rad` at each end (ranges narrower than
/// twice the margin keep their middle).
fn shrunk(hand: &HandModel, margin_rad: f64) -> HandModel {
    let mut hand = hand.clone();
    for chain in &mut hand.chains {
        for dof in &mut chain.dofs {
            let m = margin_rad.min(0.5 * (dof.upper_rad - dof.lower_rad) - 1e-6).max(0.0);
            dof.lower_rad += m;
            dof.upper_rad -= m;
        }
    }
    hand
}

/// Each joint's distance to its nearer limit, the smallest over the hand.
fn min_margin_rad(hand: &HandModel, q: &[f64; JOINTS]) -> f64 {
    hand.joint_limits().iter().zip(q).map(|(&(lo, hi), &a)| (a - lo).min(hi - a)).fold(f64::INFINITY, f64::min)
}

/// The object's motion over the task's reference, as rigid motions in the palm frame about
/// the object's starting pose `start_palm`: `samples` evenly spaced times over the motion.
fn reference_motions(
    task: Task,
    timing: &TimingConfig,
    start_palm: &Isometry3<f64>,
    samples: usize,
) -> Vec<Isometry3<f64>> {
    let mount = palm_in_world();
    let start_world = mount * start_palm;
    let motion_s = task.motion_s(timing);
    (1..=samples)
        .map(|k| {
            let t = motion_s * k as f64 / samples as f64;
            let target_palm = mount.inverse() * task.reference_world(&start_world, t, timing);
            target_palm * start_palm.inverse()
        })
        .collect()
}

/// How far a fingertip may fall behind its carried place and the grasp still count as
/// following the reference (m).
const TRACKING_TOLERANCE_M: f64 = 2e-4;

/// The fingertip centres carried with the object along `motions`, each solved by `solver`'s IK
/// (the hand with its ranges shrunk) from the last posture: the smallest margin to `hand`'s
/// true limits met on the way, and whether every fingertip followed its carried place.
fn margin_along(
    solver: &HandModel,
    hand: &HandModel,
    posture: &[f64; JOINTS],
    motions: &[Isometry3<f64>],
) -> (f64, bool) {
    let tips: [Point3<f64>; FINGERS] = std::array::from_fn(|i| hand.chains[i].tip_centre(posture));
    let mut q = *posture;
    let mut worst = min_margin_rad(hand, &q);
    let mut followed = true;
    for motion in motions {
        for (i, chain) in solver.chains.iter().enumerate() {
            let (solved, remaining) = chain.solve_tip_position(&q, &(motion * tips[i]), 60);
            followed &= remaining <= TRACKING_TOLERANCE_M;
            q[chain.finger.joint_range()].copy_from_slice(&solved[chain.finger.joint_range()]);
        }
        worst = worst.min(min_margin_rad(hand, &q));
    }
    (worst, followed)
}

/// Chooses the object's place and the pre-grasp for an object `half_width_m` thick along the
/// grasp axis and `half_length_m` long, nominally at `nominal_palm`, for the object motions
/// `motions` (see [`reference_motions`]). The fingertips wait `clearance_m` off the object.
#[allow(clippy::too_many_arguments)]
fn grasp_with_room(
    hand: &HandModel,
    nominal_palm: &Point3<f64>,
    half_width_m: f64,
    half_length_m: f64,
    clearance_m: f64,
    name: &str,
    spread_m: Option<f64>,
    motions: &[Isometry3<f64>],
) -> Result<GraspWithRoom, Unreachable> {
    let axis = grasp_axis_palm();
    let across = Vector3::x().cross(&axis);
    let mut offsets = Vec::new();
    for &a in &AXIS_OFFSETS_M {
        for &b in &ACROSS_OFFSETS_M {
            for &c in &SPREAD_OFFSETS_M {
                offsets.push(axis * a + across * b + Vector3::x() * c);
            }
        }
    }
    let candidates = offsets.iter().map(|o| nominal_palm + o);
    grasp_with_room_among(hand, candidates, half_width_m, half_length_m, clearance_m, name, spread_m, motions)
}

/// [`grasp_with_room`] among the object places `centres` (palm frame), the earlier kept on a tie.
#[allow(clippy::too_many_arguments)]
fn grasp_with_room_among(
    hand: &HandModel,
    centres: impl IntoIterator<Item = Point3<f64>>,
    half_width_m: f64,
    half_length_m: f64,
    clearance_m: f64,
    name: &str,
    spread_m: Option<f64>,
    motions: &[Isometry3<f64>],
) -> Result<GraspWithRoom, Unreachable> {
    let mut best: Option<GraspWithRoom> = None;
    let mut first_error = None;
    for centre in centres {
        for &margin in &MARGINS_RAD {
            let room = shrunk(hand, margin);
            let posture =
                match pregrasp_posture_at(&room, &centre, half_width_m, half_length_m, clearance_m, name, spread_m) {
                    Ok(posture) => posture,
                    Err(e) => {
                        first_error.get_or_insert(e);
                        continue;
                    }
                };
            // The shrunk hand's IK follows the reference, or the true hand's decides by its
            // own margins (a fingertip that cannot follow is at a limit).
            let (min_margin_rad, followed) = margin_along(&room, hand, &posture, motions);
            let min_margin_rad = if followed { min_margin_rad } else { margin_along(hand, hand, &posture, motions).0 };
            if best.as_ref().is_none_or(|b| min_margin_rad > b.min_margin_rad + 1e-3) {
                best = Some(GraspWithRoom { centre_palm: centre, posture, min_margin_rad });
            }
            break;
        }
    }
    best.ok_or_else(|| first_error.expect("a candidate failed"))
}

/// The nominal place of an object `half_width_m` thick (palm frame): the grasp centre, moved
/// towards the thumb for objects thinner than the preset cylinder.
fn nominal_centre_palm(half_width_m: f64) -> Point3<f64> {
    Point3::from(GRASP_CENTRE_PALM) + grasp_axis_palm() * object_placement_m(half_width_m)
}

fn main() {
    let hand = HandModel::shadow();
    let timing = TimingConfig::default();
    println!("| object | motion | nominal pre-grasp | with room | its place (mm from nominal, palm x y z) |");
    println!("|---|---|---|---|---|");
    for name in ["sphere", "cylinder", "box"] {
        let object = ObjectSpec::resolve(name).expect("a preset");
        let (half_width, half_length) = (object.half_width_y_m(), object.half_length_z_m());
        let nominal = nominal_centre_palm(half_width);
        let start = Isometry3::from_parts(nominal.coords.into(), palm_in_world().rotation.inverse());
        for task in Task::ALL {
            let motions = reference_motions(task, &timing, &start, REFERENCE_SAMPLES);
            let at_nominal = grasp_with_room_among(&hand, [nominal], half_width, half_length, 0.008, name, None, &[])
                .map(|g| g.min_margin_rad);
            let plain = pregrasp_posture_at(&hand, &nominal, half_width, half_length, 0.008, name, None)
                .map(|q| margin_along(&hand, &hand, &q, &motions).0);
            let room = grasp_with_room(&hand, &nominal, half_width, half_length, 0.008, name, None, &motions);
            match (plain, room, at_nominal) {
                (Ok(plain), Ok(room), Ok(_)) => {
                    let offset: Vec<String> =
                        (room.centre_palm - nominal).iter().map(|v| format!("{:.0}", v * 1e3)).collect();
                    println!(
                        "| {name} | {} | {plain:.3} rad | {:.3} rad | {} |",
                        task.name(),
                        room.min_margin_rad,
                        offset.join(", ")
                    );
                }
                (a, b, _) => {
                    println!("| {name} | {} | {:?} | {:?} | |", task.name(), a.err(), b.err().map(|e| e.to_string()))
                }
            }
        }
    }
}
