//! One controller cycle for four fingers: both planners, the composite controller and the IK.

use criterion::{Criterion, criterion_group, criterion_main};
use inhand_services::controller::Controller;
use inhand_shared::config::{ControllerConfig, TimingConfig};
use inhand_shared::frames::{FingertipContact, FrameHeader, JOINTS, Phase, Pose, SimState};
use inhand_shared::hand::{Finger, GRASP_CENTRE_PALM, HandModel, grasp_axis_palm};
use inhand_shared::task::Task;
use nalgebra::Point3;
use std::hint::black_box;

fn grasp_state(hand: &HandModel) -> SimState {
    let centre = Point3::from(GRASP_CENTRE_PALM);
    let axis = grasp_axis_palm();
    let mut q = [0.6; JOINTS];
    let mut fingertips = [FingertipContact::NONE; 4];
    for finger in Finger::ALL {
        let x = [0.015, 0.030, 0.011, -0.008][finger.index()];
        let side = if finger == Finger::Thumb { -1.0 } else { 1.0 };
        let tip = Point3::new(x, centre.y, centre.z) + axis * (side * 0.024);
        let (solved, _) = hand.chain(finger).solve_tip_position(&q, &tip, 500);
        q[finger.joint_range()].copy_from_slice(&solved[finger.joint_range()]);
        let contact = tip - axis * (side * 0.010);
        fingertips[finger.index()] =
            FingertipContact { location_palm_m: contact.coords.into(), force_n: 0.9, in_contact: 1, _reserved: 0 };
    }
    let mut object = Pose::IDENTITY;
    object.position_m = GRASP_CENTRE_PALM;
    SimState {
        header: FrameHeader {
            seq: 1500,
            sim_time_ns: 1_500_000_000,
            phase: Phase::Manipulate as u32,
            ..FrameHeader::ZERO
        },
        joint_angles_rad: q,
        fingertips,
        object_pose_palm: object,
    }
}

fn controller_step(c: &mut Criterion) {
    let hand = HandModel::shadow();
    let mut state = grasp_state(&hand);
    let mut controller = Controller::new(hand, ControllerConfig::default(), TimingConfig::default(), Task::TranslateY);
    c.bench_function("controller_step_4_fingers", |b| {
        b.iter(|| {
            state.header.sim_time_ns += 1_000_000;
            black_box(controller.step(black_box(&state)))
        })
    });
}

criterion_group!(benches, controller_step);
criterion_main!(benches);
