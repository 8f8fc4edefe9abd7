//! One rapier step of the simulator with the hand holding the cylinder: the grasp is closed and
//! released with the real controller first, then each iteration applies the controller's
//! command, steps the physics and senses the contacts (what the simulator process does per
//! cycle). Side by side: the same step of the sphere and the box.

use criterion::{Criterion, criterion_group, criterion_main};
use inhand_controller::Controller;
use inhand_frames::Phase;
use inhand_model::config::InhandConfig;
use inhand_model::gravity::Gravity;
use inhand_model::hand::HandModel;
use inhand_model::object::ObjectSpec;
use inhand_model::scenario::Scenario;
use inhand_model::task::Task;
use inhand_sim_rapier::Simulation;
use std::hint::black_box;

/// A simulation whose hand holds `object`, at the start of manipulation.
fn holding(object: &str) -> (Simulation, Controller) {
    let config = InhandConfig::default();
    let task = Task::TranslateY;
    let object = ObjectSpec::resolve(object).expect("preset");
    let scenario = Scenario::new(&object, task, &config.timing, Gravity::Axis).expect("reachable");
    let mut sim = Simulation::new(&scenario, 1).expect("scene");
    let mut controller = Controller::new(HandModel::shadow(), config.controller.clone(), config.timing.clone(), task);
    while sim.phase() != Phase::Manipulate {
        let (state, _) = sim.observe();
        let command = controller.step(&state);
        sim.advance(&command);
    }
    (sim, controller)
}

fn sim_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("sim_step_holding");
    for object in ["cylinder", "sphere", "box"] {
        let (mut sim, mut controller) = holding(object);
        let (state, _) = sim.observe();
        let command = controller.step(&state);
        group.bench_function(object, |b| {
            b.iter(|| {
                sim.advance(black_box(&command));
                black_box(sim.observe());
            })
        });
    }
    group.finish();
}

criterion_group!(benches, sim_step);
criterion_main!(benches);
