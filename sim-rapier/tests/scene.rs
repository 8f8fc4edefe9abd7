//! The rapier scene agrees with the hand model's kinematics, its servos track their targets,
//! and tactile sensing reports only touching contacts, on the object's surface, with force.

use inhand_shared::frames::JOINTS;
use inhand_shared::hand::{Finger, HandModel, palm_in_world};
use inhand_shared::object::{ObjectSpec, Shape};
use inhand_sim_rapier::{Scene, SimSettings, pregrasp_posture};
use nalgebra::Point3;

fn cylinder() -> ObjectSpec {
    ObjectSpec::resolve("cylinder").unwrap()
}

fn pregrasp(object: &ObjectSpec) -> [f64; JOINTS] {
    pregrasp_posture(&HandModel::shadow(), object.half_width_y_m(), object.half_length_z_m(), 0.008, &object.name)
        .unwrap()
}

#[test]
fn rapier_link_poses_match_the_kinematics_of_the_same_urdf() {
    let object = cylinder();
    let q = pregrasp(&object);
    let scene = Scene::new(&object, &q, SimSettings::default()).unwrap();
    let hand = HandModel::shadow();
    let measured = scene.joint_angles();
    for k in 0..JOINTS {
        assert!((measured[k] - q[k]).abs() < 1e-5, "joint {k}: set {} read {}", q[k], measured[k]);
    }
    for finger in Finger::ALL {
        let expected = palm_in_world() * hand.chain(finger).forward(&q).tip();
        let actual = scene.tip_link_pose_world(finger);
        assert!((expected.translation.vector - actual.translation.vector).norm() < 1e-5, "{finger:?} tip position");
        assert!(expected.rotation.angle_to(&actual.rotation) < 1e-4, "{finger:?} tip orientation");
    }
}

#[test]
fn servos_track_a_commanded_posture_in_free_space() {
    let object = cylinder();
    let q = pregrasp(&object);
    let mut scene = Scene::new(&object, &q, SimSettings::default()).unwrap();
    // Open the first finger a little, away from the object.
    let mut target = q;
    target[6] -= 0.1;
    scene.command(&target);
    for _ in 0..400 {
        scene.step();
    }
    let reached = scene.joint_angles();
    // Gravity on the links leaves a small servo offset (stiffness 5 N·m/rad).
    assert!((reached[6] - target[6]).abs() < 0.01, "FFJ3 at {} for {}", reached[6], target[6]);
}

#[test]
fn only_touching_contacts_are_sensed() {
    let object = cylinder();
    let q = pregrasp(&object);
    let mut scene = Scene::new(&object, &q, SimSettings::default()).unwrap();
    scene.step();
    let sensed = scene.sense();
    assert!(sensed.fingertips.iter().all(|c| c.in_contact == 0), "no fingertip touches in the pre-grasp");

    // Drive the middle fingertip 1.5 cm into the fixed cylinder: it touches and presses.
    let hand = HandModel::shadow();
    let chain = hand.chain(Finger::Middle);
    let tip = chain.tip_centre(&q);
    let towards = (Point3::from(inhand_shared::hand::GRASP_CENTRE_PALM) - tip).normalize() * 0.015;
    let (target, _) = chain.solve_tip_position(&q, &(tip + towards), 200);
    scene.command(&target);
    for _ in 0..300 {
        scene.step();
    }
    let sensed = scene.sense();
    let middle = sensed.fingertips[Finger::Middle.index()];
    assert_eq!(middle.in_contact, 1);
    assert!(middle.force_n > 0.05, "force {}", middle.force_n);
    // The location lies on the cylinder's surface (axis along world z through the origin).
    let world = palm_in_world() * Point3::from(middle.location_palm_m);
    let Shape::Cylinder { radius_m, .. } = object.shape else { unreachable!() };
    let radial = (world.x * world.x + world.y * world.y).sqrt();
    assert!((radial - radius_m).abs() < 0.0015, "contact {radial} m from the axis");
    assert_eq!(sensed.truth.contacts[Finger::Middle.index()].in_contact, 1);
    assert_eq!(sensed.fingertips[Finger::Thumb.index()].in_contact, 0);
}

#[test]
fn every_preset_has_a_reachable_pregrasp() {
    for name in ["sphere", "cylinder", "box"] {
        let object = ObjectSpec::resolve(name).unwrap();
        Scene::new(&object, &pregrasp(&object), SimSettings::default()).unwrap();
    }
}
