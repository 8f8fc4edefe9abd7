//! The rapier scene agrees with the hand model's kinematics, its servos track their targets,
//! and tactile sensing reports only touching contacts, on the object's surface, with force.

use inhand_frames::JOINTS;
use inhand_model::hand::{Finger, HandModel, palm_in_world};
use inhand_model::object::{ObjectSpec, Shape};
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
    let towards = (Point3::from(inhand_model::hand::GRASP_CENTRE_PALM) - tip).normalize() * 0.015;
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

#[test]
fn a_released_object_falls_along_the_scenarios_gravity() {
    use inhand_model::gravity::Gravity;
    let object = cylinder();
    let q = pregrasp(&object);
    for (gravity, axis) in [(Gravity::Axis, 2), (Gravity::Sideways, 0), (Gravity::Vector([0.0, 0.0, -3.0]), 2)] {
        let settings = SimSettings { gravity_m_s2: gravity.world_m_s2(), ..SimSettings::default() };
        let mut scene = Scene::new(&object, &q, settings).unwrap();
        scene.set_object_fixed(false);
        let start = scene.sense().truth.object_pose_world.position_m[axis];
        // 50 ms: 12 mm at g, before the object reaches the palm or a finger.
        for _ in 0..50 {
            scene.step();
        }
        let truth = scene.sense().truth;
        let g = gravity.world_m_s2()[axis];
        let fallen = truth.object_pose_world.position_m[axis] - start;
        let expected = 0.5 * g * 0.05f64.powi(2);
        assert!((fallen - expected).abs() < 0.1 * expected.abs(), "{gravity}: fell {fallen} m, expected {expected}");
        assert!((truth.object_linear_velocity_m_s[axis] - g * 0.05).abs() < 0.05, "{gravity}");
    }
}

#[test]
fn a_total_force_reading_exceeds_the_normal_one_on_a_sliding_contact() {
    use inhand_model::config::ForceReading;
    // A heavy cylinder of friction 0.5 in a light grip: released, it slides down the fingertips.
    let object = ObjectSpec { mass_kg: 0.5, friction: 0.5, ..cylinder() };
    let hand = HandModel::shadow();
    let touching = pregrasp_posture(&hand, object.half_width_y_m(), object.half_length_z_m(), 0.0, "cylinder").unwrap();
    // Each fingertip's target 1.5 mm into the object, along the grasp axis.
    let mut pressed = touching;
    for chain in &hand.chains {
        let side = if chain.finger == Finger::Thumb { 1.0 } else { -1.0 };
        let tip = chain.tip_centre(&touching);
        let step = inhand_model::hand::grasp_axis_palm() * (side * 0.0015);
        for (index, value) in chain.ik_step(&touching, &tip, &step, 0.002).targets {
            pressed[index] = value;
        }
    }
    let settings = SimSettings { force_reading: ForceReading::Total, ..SimSettings::default() };
    let mut scene = Scene::new(&object, &touching, settings).unwrap();
    scene.command(&pressed);
    for _ in 0..300 {
        scene.step();
    }
    scene.set_object_fixed(false);
    let bound = (1.0f64 + 0.5 * 0.5).sqrt();
    let mut sliding = 0;
    for _ in 0..30 {
        scene.step();
        let sensed = scene.sense();
        for f in 0..4 {
            let (reading, normal) = (sensed.fingertips[f].force_n, sensed.truth.contacts[f].force_n);
            if normal <= 0.0 {
                continue;
            }
            // Never below the normal force, never above it with friction at the cone's edge.
            assert!(reading >= normal - 1e-9, "finger {f}: reading {reading} below the normal force {normal}");
            assert!(reading <= normal * (bound + 0.01), "finger {f}: reading {reading} outside the cone of {normal}");
            if reading > 1.05 * normal {
                sliding += 1;
            }
        }
    }
    let fell = scene.sense().truth.object_pose_world.position_m[2];
    assert!(fell < -0.001, "the object slides down the fingers (z {fell} m)");
    assert!(sliding > 10, "sliding contacts read their friction too ({sliding} readings above 1.05 × normal)");
    // The normal reading is the normal force itself.
    let mut scene = Scene::new(&object, &touching, SimSettings::default()).unwrap();
    scene.command(&pressed);
    for _ in 0..300 {
        scene.step();
    }
    scene.set_object_fixed(false);
    for _ in 0..30 {
        scene.step();
        let sensed = scene.sense();
        for f in 0..4 {
            assert_eq!(sensed.fingertips[f].force_n, sensed.truth.contacts[f].force_n);
        }
    }
}
