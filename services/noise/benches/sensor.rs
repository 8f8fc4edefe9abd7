//! The noise injector's cost per frame: every sensor model on (the paper's sensor with tactels,
//! correlated noise and a threshold, plus biases, force resolution, dropouts, latency and pose
//! noise), against the paper's white noise alone and against everything off.

use criterion::{Criterion, criterion_group, criterion_main};
use inhand_frames::{FINGERS, FingertipContact, FrameHeader, Pose, SimState};
use inhand_model::config::{SensingConfig, SensorPreset};
use inhand_model::hand::{HandModel, grasp_contacts, pregrasp_posture};
use inhand_noise::SensorModel;
use std::hint::black_box;

/// The hand closed on the cylinder, every fingertip touching where it would.
fn grasping() -> SimState {
    let hand = HandModel::shadow();
    let q = pregrasp_posture(&hand, 0.014, 0.045, 0.0, "cylinder").unwrap();
    let contacts = grasp_contacts(&hand, &q);
    SimState {
        header: FrameHeader::ZERO,
        joint_angles_rad: q,
        fingertips: std::array::from_fn::<_, FINGERS, _>(|i| FingertipContact {
            location_palm_m: contacts[i].coords.into(),
            force_n: 0.8,
            in_contact: 1,
            _reserved: 0,
        }),
        object_pose_palm: Pose::IDENTITY,
        tactile_time_ns: 0,
        pose_time_ns: 0,
    }
}

fn bench(c: &mut Criterion) {
    let state = grasping();
    let everything = SensingConfig {
        bias_location_m: 0.001,
        bias_force_gain: 0.05,
        bias_force_offset_n: 0.02,
        force_resolution_n: 0.01,
        dropout_probability: 0.01,
        dropout_cycles: 5,
        tactile_rate_hz: 100.0,
        tactile_latency_s: 0.01,
        pose_rate_hz: 30.0,
        pose_latency_s: 0.04,
        pose_position_sigma_m: 0.001,
        pose_orientation_sigma_rad: 0.01,
        ..SensorPreset::Paper.sensing()
    };
    let white = SensingConfig { position_sigma_m: 0.005, force_sigma_n: 0.3, ..SensingConfig::default() };
    for (name, config) in
        [("every model on", everything), ("white noise", white), ("all off", SensingConfig::default())]
    {
        let mut model = SensorModel::new(&config, 1, 0.001);
        c.bench_function(&format!("sensor frame, {name}"), |b| b.iter(|| black_box(model.apply(black_box(&state)))));
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
