//! One controller cycle for four fingers: both planners, the composite controller and the IK.

use criterion::{Criterion, criterion_group, criterion_main};
use inhand_controller::Controller;
use inhand_frames::{FingertipContact, FrameHeader, Phase, Pose, SimState};
use inhand_model::config::{ControllerConfig, TimingConfig};
use inhand_model::hand::{GRASP_CENTRE_PALM, HandModel, grasp_contacts, pregrasp_posture};
use inhand_model::task::Task;
use std::hint::black_box;

fn grasp_state(hand: &HandModel) -> SimState {
    let q = pregrasp_posture(hand, 0.014, 0.045, 0.0, "cylinder").expect("reachable");
    let contacts = grasp_contacts(hand, &q);
    let fingertips = contacts.map(|c| FingertipContact {
        location_palm_m: c.coords.into(),
        force_n: 0.9,
        in_contact: 1,
        _reserved: 0,
    });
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
        tactile_time_ns: 1_500_000_000,
        pose_time_ns: 1_500_000_000,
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
