//! The paper preset runs the paper's planner exactly (eq. 3–5: centroid directions, zero net
//! force, zero moment), and each of inhand's changes is switched by its one key: over the
//! paper preset, setting one key changes the commands and setting all six gives inhand's.

use inhand_controller::{Controller, plan_forces};
use inhand_frames::{
    FINGERS, FingertipContact, FrameHeader, JOINTS, JointCommand, Phase, Pose, SimState, state_flag_tip_invalid,
};
use inhand_model::config::{ControllerConfig, InhandConfig, Preset};
use inhand_model::hand::{HandModel, grasp_contacts, palm_in_world, pregrasp_posture};
use inhand_model::task::Task;
use nalgebra::{Isometry3, Point3, Vector3};

fn grasp() -> ([f64; JOINTS], [Point3<f64>; FINGERS]) {
    let hand = HandModel::shadow();
    let q = pregrasp_posture(&hand, 0.014, 0.045, 0.0, "cylinder").unwrap();
    (q, grasp_contacts(&hand, &q))
}

#[test]
fn the_paper_presets_planner_is_eq_3_to_5() {
    let paper = Preset::Paper.config().controller;
    let (_, contacts) = grasp();
    let plan = plan_forces(&contacts, &[true; FINGERS], paper.grip_force_n, paper.opposition_blend).unwrap();
    let n = FINGERS as f64;
    let centroid = Point3::from(contacts.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n);
    let (mut force, mut moment) = (Vector3::zeros(), Vector3::zeros());
    for i in 0..FINGERS {
        // Eq. 3: every direction points from its contact to the centroid.
        let eq3 = (centroid - contacts[i]).normalize();
        assert!((plan.directions[i] - eq3).norm() < 1e-15, "finger {i}: {} vs {eq3}", plan.directions[i]);
        assert!(plan.magnitudes_n[i] > 0.0);
        let f = plan.directions[i] * plan.magnitudes_n[i];
        force += f;
        moment += (contacts[i] - Point3::origin()).cross(&f);
    }
    // Eq. 4–5: the forces cancel, and so (their lines meeting in the centroid) do their
    // moments, about any point; the mean magnitude is the grip force.
    assert!(force.norm() < 1e-12, "net force {force}");
    assert!(moment.norm() < 1e-12, "net moment {moment}");
    assert!((plan.magnitudes_n.iter().sum::<f64>() / n - paper.grip_force_n).abs() < 1e-12);
}

/// Inhand's changes, each one key.
const CHANGES: [&str; 7] = [
    "opposition_blend",
    "min_fingertip_distance_m",
    "contact_filter_s",
    "force_filter_s",
    "grip_rise_n_per_s",
    "estimate_state",
    "carry_load",
];

/// Sets `key` of `to` to its value in `from`.
fn copy_key(key: &str, from: &ControllerConfig, to: &mut ControllerConfig) {
    match key {
        "opposition_blend" => to.opposition_blend = from.opposition_blend,
        "min_fingertip_distance_m" => to.min_fingertip_distance_m = from.min_fingertip_distance_m,
        "contact_filter_s" => to.contact_filter_s = from.contact_filter_s,
        "force_filter_s" => to.force_filter_s = from.force_filter_s,
        // The adaptive grip comes with its margin through the release.
        "grip_rise_n_per_s" => {
            to.grip_rise_n_per_s = from.grip_rise_n_per_s;
            to.release_grip_force_n = from.release_grip_force_n;
        }
        // The state estimators come with their filter, the delay-scaled force gains, the
        // speed limit, the thumb's posture turn and the firmer grip under late readings.
        "estimate_state" => {
            to.estimate_state = from.estimate_state;
            to.pose_filter_s = from.pose_filter_s;
            to.delay_reference_s = from.delay_reference_s;
            to.late_contact_speed_m_s = from.late_contact_speed_m_s;
            to.contact_memory_s = from.contact_memory_s;
            to.null_space_rate_rad_s = from.null_space_rate_rad_s;
            to.late_grip_force_n = from.late_grip_force_n;
        }
        "carry_load" => to.carry_load = from.carry_load,
        _ => unreachable!("{key} is not a change"),
    }
}

/// The commands answering a sequence of noisy readings of a grasp whose first and middle
/// fingertips are close together (so that the spacing guard has something to do), whose
/// object slides (so that the adaptive grip has) and whose middle fingertip's sensor drops
/// a sample now and then (so that the state estimators have).
fn commands(config: &ControllerConfig) -> Vec<JointCommand> {
    let (mut q, contacts) = grasp();
    // The first finger turned towards the middle one: their tips 2 cm apart.
    q[inhand_model::hand::Finger::First.joint_range().start] = 0.30;
    let hand = HandModel::shadow();
    let contacts: [Point3<f64>; FINGERS] =
        std::array::from_fn(|i| if i == 1 { hand.chains[1].tip_centre(&q) } else { contacts[i] });
    let timing = InhandConfig::default().timing;
    let mut controller = Controller::new(hand, config.clone(), timing, Task::TranslateY);
    // The object slides down through the still fingers at 50 mm/s (which the adaptive grip
    // senses), over 100 cycles: five of its slip windows.
    let object_at =
        |k: u64| Pose::from_isometry(&(palm_in_world().inverse() * Isometry3::translation(0.0, 0.0, -5e-5 * k as f64)));
    (0..100u64)
        .map(|k| {
            let object = object_at(k);
            // A deterministic wobble of a millimetre and a tenth of a newton.
            let wobble = |i: usize| ((k * 7 + i as u64 * 3) % 5) as f64 - 2.0;
            let dropped = k % 7 == 3;
            let state = SimState {
                header: FrameHeader {
                    seq: k,
                    sim_time_ns: k * 1_000_000,
                    phase: Phase::Stabilise as u32,
                    flags: if dropped { state_flag_tip_invalid(2) } else { 0 },
                    ..FrameHeader::ZERO
                },
                joint_angles_rad: q,
                fingertips: std::array::from_fn(|i| FingertipContact {
                    location_palm_m: (contacts[i].coords + Vector3::repeat(0.0005 * wobble(i))).into(),
                    force_n: 0.8 + 0.05 * wobble(i),
                    // An invalid sample reads as no contact, as the noise injector sends it.
                    in_contact: u32::from(!(dropped && i == 2)),
                    _reserved: 0,
                }),
                object_pose_palm: object,
                tactile_time_ns: k * 1_000_000,
                pose_time_ns: k * 1_000_000,
            };
            controller.step(&state)
        })
        .collect()
}

fn same(a: &[JointCommand], b: &[JointCommand]) -> bool {
    a.iter()
        .zip(b)
        .all(|(x, y)| x.target_joint_angles_rad == y.target_joint_angles_rad && x.planned_force_n == y.planned_force_n)
}

#[test]
fn each_change_is_switched_by_its_one_key() {
    let (paper, inhand) = (Preset::Paper.config().controller, Preset::Inhand.config().controller);
    let baseline = commands(&paper);
    let mut all = paper.clone();
    for key in CHANGES {
        let mut one = paper.clone();
        copy_key(key, &inhand, &mut one);
        assert_ne!(one, paper, "{key} differs between the presets");
        assert!(!same(&commands(&one), &baseline), "{key} alone changes nothing");
        copy_key(key, &inhand, &mut all);
    }
    // All of them over the paper's controller are inhand's controller, nothing else.
    assert_eq!(all, inhand);
    assert!(same(&commands(&all), &commands(&inhand)));
}
