//! MuJoCo, the bridge's second engine, in the simulator's place: the same controller, noise
//! injector, frames and lockstep protocol, a third physics engine. Needs the bridge's Python
//! environment (`bash scripts/setup-bridge.sh`; `scripts/test.sh` runs it first).

mod bridge_engine;

use inhand_tests::{binary, fresh_dir, inhand_run, json_of, summary_of};
use std::process::Command;

#[test]
fn mujoco_translates_the_cylinder_within_the_papers_bound_and_replays_to_the_bit() {
    if !inhand_tests::python_env(&inhand_launcher::bridge::locate().python, "bash scripts/setup-bridge.sh") {
        return;
    }
    let out = fresh_dir("mujoco");
    let summary =
        summary_of(&inhand_run(&["--sim", "mujoco", "--object", "cylinder", "--motion", "translate-y"], &out));
    let outcome = &summary.outcome;
    assert_eq!(summary.sim, "mujoco", "{summary:?}");
    assert!(outcome.success && outcome.max_tracking_error_ratio < 0.2, "{summary:?}");
    assert_eq!(outcome.contacts_lost, 0, "{summary:?}");
    let log = inhand_recorder::read_log(&out.join("episode.log")).unwrap();
    assert_eq!(log.header.sim, "mujoco");
    assert_eq!(log.records.len() as u64, outcome.cycles + 1);
    // The object is held where it started through the grasp (the weld), then free.
    let grasp_end = log.records.iter().rposition(|r| r.truth.object_fixed == 1).unwrap();
    let held = log.records[grasp_end].truth.object_pose_world.position_m;
    assert!(held.iter().all(|x| x.abs() < 1e-4), "the object moved in the grasp: {held:?}");
    assert!(log.records[grasp_end + 1..].iter().all(|r| r.truth.object_fixed == 0));
    // MuJoCo in lockstep is deterministic: the recorded commands, played to a fresh process,
    // move the object along the recorded trajectory to the bit; the controller replays them.
    let replay = |mode: &str| {
        json_of(
            &Command::new(binary("inhand")).args(["replay", out.to_str().unwrap(), mode, "--json"]).output().unwrap(),
        )
    };
    let open_loop = replay("--open-loop");
    assert_eq!(
        (open_loop["sim"].as_str(), open_loop["bit_exact"].as_bool()),
        (Some("mujoco"), Some(true)),
        "{open_loop}"
    );
    assert_eq!(replay("--controller")["bit_exact"], true);
    std::fs::remove_dir_all(out).unwrap();
}

/// The shared command filter in a MuJoCo run: corrupt commands are counted, never applied, and
/// the episode still succeeds.
#[test]
fn mujoco_holds_through_corrupt_commands_and_counts_them() {
    if !inhand_tests::python_env(&inhand_launcher::bridge::locate().python, "bash scripts/setup-bridge.sh") {
        return;
    }
    bridge_engine::holds_through_corrupt_commands_and_counts_them("mujoco");
}

/// An environment without MuJoCo (here: the bridge's Python with its site-packages off) is
/// named, with the command that sets it up, and the run ends with bad input.
#[test]
fn a_bridge_environment_without_mujoco_names_the_command_that_sets_it_up() {
    if !inhand_tests::python_env(&inhand_launcher::bridge::locate().python, "bash scripts/setup-bridge.sh") {
        return;
    }
    let out = fresh_dir("nomujoco");
    let wrapper = out.join("python-without-site");
    let python = inhand_launcher::bridge::locate().python;
    std::fs::write(&wrapper, format!("#!/bin/sh\nexec {} -S \"$@\"\n", python.display())).unwrap();
    std::fs::set_permissions(&wrapper, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
    let run_out = out.join("run");
    let output = Command::new(binary("inhand"))
        .args(["run", "--sim", "mujoco", "--out", run_out.to_str().unwrap()])
        .env("INHAND_PYTHON", &wrapper)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{stderr}");
    let error = stderr.lines().last().unwrap();
    assert!(
        error.contains("bridge-mujoco")
            && error.contains("mujoco is not installed")
            && error.contains("bash scripts/setup-bridge.sh"),
        "{error}"
    );
    std::fs::remove_dir_all(out).unwrap();
}

#[test]
fn real_time_on_mujoco_is_refused_before_anything_starts() {
    if !inhand_tests::python_env(&inhand_launcher::bridge::locate().python, "bash scripts/setup-bridge.sh") {
        return;
    }
    bridge_engine::real_time_is_refused_before_anything_starts("mujoco", "bridge-mujoco steps in lockstep only");
}

#[test]
fn the_mujoco_process_refuses_a_peer_of_another_frame_version_naming_both() {
    if !inhand_tests::python_env(&inhand_launcher::bridge::locate().python, "bash scripts/setup-bridge.sh") {
        return;
    }
    bridge_engine::refuses_a_peer_of_another_frame_version_naming_both("mujoco");
}
