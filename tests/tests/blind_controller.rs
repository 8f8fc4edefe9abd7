//! The controller is blind to the object: given the same sensed states, the controller stage
//! built for one object (a 30 g cylinder, friction 0.8) and the stage built for another (a
//! 60 g box, friction 0.4, from a file) answer with bit-identical commands. The states come
//! from a real rapier episode of the cylinder, run through the controller's own loop in memory.

use inhand_controller_process::ControllerStage;
use inhand_frames::{Phase, SimState};
use inhand_runtime::memory::run_in_memory;
use inhand_runtime::run::run_tag;
use inhand_runtime::{EpisodeArgs, Run, RunOptions};
use inhand_sim_rapier::Simulation;

const RUN: &str = "blind";

fn run_of(object: &str) -> Run {
    let episode = EpisodeArgs { object: object.into(), ..EpisodeArgs::default() };
    RunOptions::lockstep(episode, RUN, "unused").resolve().expect("valid run")
}

/// The sensed states of a cylinder episode driven by its own controller, up to `steps`.
fn cylinder_states(steps: u64) -> Vec<SimState> {
    let run = run_of("cylinder");
    let e = &run.episode;
    let mut sim = Simulation::for_episode(e, run_tag(RUN)).expect("scene");
    let mut stage = ControllerStage::new(&run);
    let mut states = Vec::new();
    while sim.seq() < steps {
        let (state, _) = sim.observe();
        let answered = run_in_memory(&mut stage, [state], run_tag(RUN), &[]);
        let command = *answered.frames().first().copied().expect("every state is answered");
        states.push(state);
        sim.advance(&command);
    }
    let (mut last, _) = sim.observe();
    last.header.phase = Phase::Done as u32;
    states.push(last);
    states
}

#[test]
fn the_same_sensed_states_give_the_same_commands_whatever_the_object() {
    let box_file = std::env::temp_dir().join(format!("inhand-blind-box-{}.toml", std::process::id()));
    std::fs::write(&box_file, "shape = \"box\"\nsize_m = [0.05, 0.03, 0.15]\nmass_kg = 0.06\nfriction = 0.4\n")
        .unwrap();
    let (cylinder, other) = (run_of("cylinder"), run_of(box_file.to_str().unwrap()));
    assert_ne!(cylinder.episode.object, other.episode.object, "two different objects");

    // Through the grasp and the release into manipulation: every branch of the controller.
    let states = cylinder_states(1200);
    let a = run_in_memory(&mut ControllerStage::new(&cylinder), states.clone(), run_tag(RUN), &[]);
    let b = run_in_memory(&mut ControllerStage::new(&other), states, run_tag(RUN), &[]);
    assert!(a.result.is_ok() && b.result.is_ok());
    assert_eq!(a.frames().len(), 1200);
    let (a, b): (Vec<_>, Vec<_>) = (a.frames(), b.frames());
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(x.target_joint_angles_rad, y.target_joint_angles_rad, "cycle {k}");
        assert_eq!(x.planned_force_n, y.planned_force_n, "cycle {k}");
    }
    // The commands did move the hand: the comparison is not of idle frames.
    assert_ne!(a[0].target_joint_angles_rad, a[1199].target_joint_angles_rad);
    std::fs::remove_file(box_file).ok();
}
