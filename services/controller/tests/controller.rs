//! The assembled controller: it reads nothing about the object but its pose, holds still when
//! the grasp is balanced, moves every contact by the same step under a translation, and
//! closes fingers that have lost their contact.

use inhand_controller::Controller;
use inhand_frames::{FINGERS, FingertipContact, FrameHeader, JOINTS, Phase, Pose, SimState};
use inhand_model::config::{ControllerConfig, TimingConfig};
use inhand_model::hand::{Finger, HandModel, grasp_contacts, palm_in_world, pregrasp_posture};
use inhand_model::task::Task;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

/// The pre-grasp posture for a 2.8 cm cylinder closed to contact, and its contact points.
fn grasp_posture(hand: &HandModel) -> ([f64; JOINTS], [Point3<f64>; FINGERS]) {
    let q = pregrasp_posture(hand, 0.014, 0.045, 0.0, "cylinder").unwrap();
    (q, grasp_contacts(hand, &q))
}

fn state(
    q: [f64; JOINTS],
    contacts: &[Point3<f64>; FINGERS],
    forces: [f64; FINGERS],
    phase: Phase,
    t_ns: u64,
) -> SimState {
    let mount = palm_in_world();
    SimState {
        header: FrameHeader { seq: t_ns / 1_000_000, sim_time_ns: t_ns, phase: phase as u32, ..FrameHeader::ZERO },
        joint_angles_rad: q,
        fingertips: std::array::from_fn(|i| FingertipContact {
            location_palm_m: contacts[i].coords.into(),
            force_n: forces[i],
            in_contact: 1,
            _reserved: 0,
        }),
        object_pose_palm: Pose::from_isometry(&(mount.inverse() * Isometry3::identity())),
        tactile_time_ns: t_ns,
        pose_time_ns: t_ns,
    }
}

/// The controller without four of inhand's additions, so that a balanced grasp is one whose
/// sensed forces are the plan: the load term (its plan follows the sensed forces' net, so that
/// sensed forces equal to one cycle's plan are not the next cycle's, see
/// `the_loaded_plan_pushes_the_sensed_net_force_and_keeps_every_finger_at_its_plan`), the
/// grip's release margin (the plan's mean is then `grip_force_n`) and the thumb's two turns in
/// its contact's null space (the posture turn and the turn off the limits: they move the
/// thumb's joints every cycle, the test grasp's THJ4 being at its limit).
fn plain(config: ControllerConfig) -> ControllerConfig {
    ControllerConfig {
        carry_load: false,
        release_grip_force_n: 0.0,
        null_space_rate_rad_s: 0.0,
        limit_avoidance_rate_rad_s: 0.0,
        ..config
    }
}

fn controller(task: Task) -> Controller {
    Controller::new(HandModel::shadow(), plain(ControllerConfig::default()), TimingConfig::default(), task)
}

/// Where each fingertip would go if the joints reached the command, relative to where the
/// contact is.
fn commanded_steps(
    hand: &HandModel,
    q: &[f64; JOINTS],
    targets: &[f64; JOINTS],
    contacts: &[Point3<f64>; FINGERS],
) -> Vec<Vector3<f64>> {
    hand.chains
        .iter()
        .enumerate()
        .map(|(i, chain)| {
            let local = chain.forward(q).tip().inverse() * contacts[i];
            chain.forward(targets).tip() * local - contacts[i]
        })
        .collect()
}

#[test]
fn a_balanced_grasp_without_motion_holds_still() {
    let hand = HandModel::shadow();
    let (q, contacts) = grasp_posture(&hand);
    let mut c = controller(Task::TranslateY);
    let planned = c.step(&state(q, &contacts, [1.0; 4], Phase::Stabilise, 0)).planned_force_n;
    let mut c = controller(Task::TranslateY);
    let command = c.step(&state(q, &contacts, planned, Phase::Stabilise, 0));
    for (i, (target, now)) in command.target_joint_angles_rad.iter().zip(q).enumerate() {
        assert!((target - now).abs() < 1e-9, "joint {i} moves {}", target - now);
    }
    let mean = planned.iter().sum::<f64>() / 4.0;
    assert!((mean - 1.0).abs() < 1e-9, "mean planned force {mean}");
}

#[test]
fn the_loaded_plan_pushes_the_sensed_net_force_and_keeps_every_finger_at_its_plan() {
    let hand = HandModel::shadow();
    let (q, contacts) = grasp_posture(&hand);
    let unloaded = controller(Task::TranslateY).step(&state(q, &contacts, [1.0; 4], Phase::Stabilise, 0));
    // A weight pressing the object onto the thumb: it senses 0.8 N more than planned.
    let mut sensed = unloaded.planned_force_n;
    sensed[0] += 0.8;
    let mut c = Controller::new(hand.clone(), ControllerConfig::default(), TimingConfig::default(), Task::TranslateY);
    let mut planned = [0.0; FINGERS];
    for k in 0..500u64 {
        planned = c.step(&state(q, &contacts, sensed, Phase::Stabilise, k * 1_000_000)).planned_force_n;
    }
    // Along the plan's directions (recomputed here from the contacts, as the planner does).
    let plan =
        inhand_controller::plan_forces(&contacts, &[true; FINGERS], 1.0, ControllerConfig::default().opposition_blend)
            .unwrap();
    let net = |f: &[f64; FINGERS]| (0..FINGERS).map(|i| plan.directions[i] * f[i]).sum::<Vector3<f64>>();
    let (wanted, got) = (net(&sensed), net(&planned));
    assert!(wanted.norm() > 0.5, "the sensed net force {wanted}");
    assert!((got - wanted).norm() < 0.02 * wanted.norm(), "planned net {got} against the sensed {wanted}");
    for i in 0..FINGERS {
        assert!(planned[i] >= unloaded.planned_force_n[i] - 1e-9, "finger {i}: {planned:?}");
    }
    // Without the load term the plan keeps zero net force whatever is sensed (up to what its
    // continuity near coplanar contacts leaves, a few percent of the grip).
    let mut off = controller(Task::TranslateY);
    let zero = off.step(&state(q, &contacts, sensed, Phase::Stabilise, 0)).planned_force_n;
    assert!(net(&zero).norm() < 0.1 * wanted.norm(), "{}", net(&zero));
}

#[test]
fn a_translation_moves_every_contact_by_the_same_step() {
    let hand = HandModel::shadow();
    let (q, contacts) = grasp_posture(&hand);
    let planned =
        controller(Task::TranslateY).step(&state(q, &contacts, [1.0; 4], Phase::Manipulate, 0)).planned_force_n;
    // At the planned forces and the motion's start nothing moves ...
    let mut c = controller(Task::TranslateY);
    let first = c.step(&state(q, &contacts, planned, Phase::Manipulate, 0));
    for (target, now) in first.target_joint_angles_rad.iter().zip(q) {
        assert!((target - now).abs() < 1e-9);
    }
    // ... half-way through the ramp the reference is well ahead of the (unmoved) object.
    let t = (TimingConfig::default().motion_s * 0.5 * 1e9) as u64;
    let command = c.step(&state(q, &contacts, planned, Phase::Manipulate, t));
    let steps = commanded_steps(&hand, &q, &command.target_joint_angles_rad, &contacts);
    let world_y = palm_in_world().inverse() * Vector3::y();
    for (i, step) in steps.iter().enumerate() {
        // The reference is 2.5 mm along world y, of which k_P^p is taken this cycle; the IK's
        // damping and linearisation lose a little.
        let wanted = 0.0025 * ControllerConfig::default().kp_position;
        let along = step.dot(&world_y);
        assert!((along - wanted).abs() < 0.1 * wanted, "finger {i} steps {along} m along y, not {wanted}");
        assert!((step - world_y * along).norm() < 0.1 * wanted, "finger {i} strays: {step}");
    }
    let reference = command.reference_pose_palm.to_isometry();
    let reference_world = palm_in_world() * reference;
    assert!((reference_world.translation.vector - Vector3::new(0.0, 0.0025, 0.0)).norm() < 1e-12);
}

#[test]
fn a_finger_without_contact_closes_towards_the_others() {
    let hand = HandModel::shadow();
    let (q, contacts) = grasp_posture(&hand);
    let mut s = state(q, &contacts, [1.0; 4], Phase::Grasp, 0);
    s.fingertips[0] = FingertipContact::NONE;
    let command = controller(Task::TranslateY).step(&s);
    let thumb = hand.chain(Finger::Thumb);
    let before = thumb.tip_centre(&q);
    let after = thumb.tip_centre(&command.target_joint_angles_rad);
    let towards_fingers = (contacts[2] - before).normalize();
    let step = ControllerConfig::default().approach_speed_m_s * TimingConfig::default().step_s;
    assert!((after - before).dot(&towards_fingers) > 0.5 * step, "the thumb did not close");
    // The other fingers, in contact and at their planned forces' neighbourhood, stay put sideways.
    for finger in [Finger::First, Finger::Ring] {
        let chain = hand.chain(finger);
        let sideways = (chain.tip_centre(&command.target_joint_angles_rad) - chain.tip_centre(&q)).x.abs();
        assert!(sideways < step, "{finger:?} moves {sideways} m sideways");
    }
}

#[test]
fn the_same_sensed_state_gives_the_same_command() {
    // The controller has no other input: two episodes of any objects that sense the same
    // state get the same command (Controller::new takes no object description at all).
    let hand = HandModel::shadow();
    let (q, contacts) = grasp_posture(&hand);
    let s = state(q, &contacts, [0.7, 1.2, 0.4, 0.9], Phase::Stabilise, 5_000_000);
    assert_eq!(controller(Task::RotateY).step(&s), controller(Task::RotateY).step(&s));
}

#[test]
fn rotation_reference_turns_about_world_y() {
    let hand = HandModel::shadow();
    let (q, contacts) = grasp_posture(&hand);
    let mut c = controller(Task::RotateY);
    c.step(&state(q, &contacts, [1.0; 4], Phase::Manipulate, 0));
    let end = (TimingConfig::default().motion_s * 1e9) as u64;
    let command = c.step(&state(q, &contacts, [1.0; 4], Phase::Manipulate, end));
    let reference_world = palm_in_world() * command.reference_pose_palm.to_isometry();
    let start_world = Isometry3::from_parts(Translation3::identity(), UnitQuaternion::identity());
    let turn = reference_world.rotation * start_world.rotation.inverse();
    let (axis, angle) = turn.axis_angle().unwrap();
    assert!((angle - 0.2).abs() < 1e-9 && (axis.into_inner() - Vector3::y()).norm() < 1e-9);
}

#[test]
fn a_force_branch_from_the_release_is_silent_before_it() {
    let hand = HandModel::shadow();
    let (q, contacts) = grasp_posture(&hand);
    // Every finger touching with far too little force: the force branch would press.
    let weak = [0.1; FINGERS];
    let from_release = plain(ControllerConfig {
        force_branch_from: inhand_model::config::ForceBranchStart::Release,
        ..ControllerConfig::default()
    });
    let mut c = Controller::new(hand.clone(), from_release, TimingConfig::default(), Task::TranslateY);
    for k in 0..50 {
        let command = c.step(&state(q, &contacts, weak, Phase::Grasp, k * 1_000_000));
        assert_eq!(command.target_joint_angles_rad, q, "cycle {k} of the grasp moved a joint");
    }
    // Released, the same readings make it press: every fingertip's commanded step has a part
    // towards the others.
    let command = c.step(&state(q, &contacts, weak, Phase::Stabilise, 50_000_000));
    let steps = commanded_steps(&hand, &q, &command.target_joint_angles_rad, &contacts);
    assert!(steps.iter().all(|s| s.norm() > 1e-7), "released, the force branch acts: {steps:?}");
    // From the grasp (the presets), it presses in the grasp already.
    let mut c = controller(Task::TranslateY);
    let command = c.step(&state(q, &contacts, weak, Phase::Grasp, 0));
    assert_ne!(command.target_joint_angles_rad, q);
}

#[test]
fn the_offset_reading_pushes_its_force_through_the_servos_and_never_runs_ahead_of_its_bound() {
    let hand = HandModel::shadow();
    let (q, contacts) = grasp_posture(&hand);
    // A fast integral, so that it saturates within the test's 3 s.
    let config = plain(ControllerConfig {
        accumulate_targets: false,
        offset_ki_force_per_s: 10.0,
        ..ControllerConfig::default()
    });
    let mut c = Controller::new(hand.clone(), config.clone(), TimingConfig::default(), Task::TranslateY);
    // Every finger touching with too little force, cycle after cycle, the posture unchanged.
    let weak = [0.1; FINGERS];
    let mut commands = Vec::new();
    for k in 0..3000 {
        let command = c.step(&state(q, &contacts, weak, Phase::Stabilise, k * 1_000_000));
        for (j, (target, now)) in command.target_joint_angles_rad.iter().zip(q).enumerate() {
            assert!((target - now).abs() <= config.max_target_lead_rad + 1e-12, "cycle {k}, joint {j}");
        }
        commands.push(command);
    }
    assert_eq!(commands[2998].target_joint_angles_rad, commands[2999].target_joint_angles_rad);
    let last = commands.pop();
    // With the integral at its limit the targets stop: an offset, remade every cycle, where
    // the accumulating reading would walk on. The servos then push F = kP·Δf + the integral's
    // force limit at each contact: the lead's torques K·(target − q), mapped back through the
    // contact's Jacobian.
    let command = last.unwrap();
    for (i, chain) in hand.chains.iter().enumerate() {
        let error = command.planned_force_n[i] - weak[i];
        let expected = config.offset_kp_force * error + config.offset_force_limit_n;
        let lead = chain.dof_values(&command.target_joint_angles_rad) - chain.dof_values(&q);
        let torque = DofVectorOf::from_fn(|d, _| {
            lead[d] * config.servo_stiffness_nm_per_rad * chain.dofs.get(d).map_or(0.0, |dof| dof.joints.len() as f64)
        });
        let jac = chain.point_jacobian(&q, &contacts[i]);
        let force = (jac * jac.transpose()).try_inverse().unwrap() * (jac * torque);
        assert!(
            (force.norm() - expected).abs() < 1e-6 * expected,
            "{:?}: the servos push {} N, the offset reading asked {expected} N",
            chain.finger,
            force.norm()
        );
    }
}

type DofVectorOf = inhand_model::hand::DofVector;
