//! The simulator's fuzz target on MuJoCo in Rust (the generated commands of
//! `inhand_tests::fuzz`, run through the runtime's in-memory source driver over the real
//! MuJoCo episode). With MuJoCo only: `--features mujoco`, after `bash scripts/setup-mujoco.sh`.
#![cfg(feature = "mujoco")]

#[test]
fn simulator_applies_only_its_runs_sound_command_for_the_cycle() {
    inhand_tests::fuzz::simulator_applies_only_its_runs_sound_command_for_the_cycle("mujoco", |run, tag| {
        inhand_sim_mujoco::Simulation::for_episode(&run.episode, tag)
    });
}
