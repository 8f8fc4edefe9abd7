//! MuJoCo in the simulator's place, on both of its hosts: in Rust (`--sim mujoco`,
//! inhand-sim-mujoco, no Python) and in the Python bridge (`--sim mujoco-py`): the same
//! controller, noise injector, frames and lockstep protocol, one library on one model. The Rust
//! host needs MuJoCo set up (`bash scripts/setup-mujoco.sh` and the build with
//! `--features inhand-sim-mujoco/mujoco`), the Python host the bridge's environment
//! (`bash scripts/setup-bridge.sh`); `scripts/test.sh` does both first.

mod bridge_engine;

use inhand_frames::FrameHeader;
use inhand_tests::{binary, fresh_dir, inhand_run, json_of, summary_of};
use std::process::Command;

use inhand_tests::rust_mujoco;

fn python_mujoco() -> bool {
    inhand_tests::python_env(&inhand_launcher::bridge::locate().python, "bash scripts/setup-bridge.sh")
}

/// The default translation on `sim`: within the paper's bound, held through the grasp by the
/// weld, then free; and deterministic: the recorded commands, played to a fresh process, move
/// the object along the recorded trajectory to the bit, and the controller replays them.
fn translates_the_cylinder_and_replays_to_the_bit(sim: &str) -> inhand_tests::TestDir {
    let out = fresh_dir(sim);
    let summary = summary_of(&inhand_run(&["--sim", sim, "--object", "cylinder", "--motion", "translate-y"], &out));
    let outcome = &summary.outcome;
    assert_eq!(summary.sim, sim, "{summary:?}");
    assert!(outcome.success && outcome.max_tracking_error_ratio < 0.2, "{summary:?}");
    assert_eq!(outcome.contacts_lost, 0, "{summary:?}");
    let log = inhand_recorder::read_log(&out.join("episode.log")).unwrap();
    assert_eq!(log.header.sim, sim);
    assert_eq!(log.records.len() as u64, outcome.cycles + 1);
    // Both hosts step MuJoCo 3.17.0, the version the Rust binding and the Python wheel pin.
    inhand_tests::assert_provenance(&summary, &out, "MuJoCo");
    assert_eq!(summary.provenance.versions.engine.as_ref().unwrap().version, "3.17.0");
    let grasp_end = log.records.iter().rposition(|r| r.truth.object_fixed == 1).unwrap();
    let held = log.records[grasp_end].truth.object_pose_world.position_m;
    assert!(held.iter().all(|x| x.abs() < 1e-4), "the object moved in the grasp: {held:?}");
    assert!(log.records[grasp_end + 1..].iter().all(|r| r.truth.object_fixed == 0));
    let replay = |mode: &str| {
        json_of(
            &Command::new(binary("inhand")).args(["replay", out.to_str().unwrap(), mode, "--json"]).output().unwrap(),
        )
    };
    let open_loop = replay("--open-loop");
    assert_eq!((open_loop["sim"].as_str(), open_loop["bit_exact"].as_bool()), (Some(sim), Some(true)), "{open_loop}");
    assert_eq!(replay("--controller")["bit_exact"], true);
    inhand_tests::assert_pictures_of(&out);
    out
}

#[test]
fn mujoco_in_rust_translates_the_cylinder_without_python_and_replays_to_the_bit() {
    if !rust_mujoco() {
        return;
    }
    let out = translates_the_cylinder_and_replays_to_the_bit("mujoco");
    let processes = std::fs::read_to_string(out.join("processes.json")).unwrap();
    assert!(processes.contains("\"inhand-sim-mujoco\"") && !processes.contains("python"), "{processes}");
}

#[test]
fn mujoco_in_python_translates_the_cylinder_and_replays_to_the_bit() {
    if !python_mujoco() {
        return;
    }
    translates_the_cylinder_and_replays_to_the_bit("mujoco-py");
}

/// One library on one model: the two hosts' episodes (the hardest of the nine, under the
/// paper's noise) agree to the bit, record by record, in everything the engine reports.
#[test]
fn both_mujoco_hosts_give_the_same_episode_to_the_bit() {
    if !rust_mujoco() || !python_mujoco() {
        return;
    }
    let args = ["--object", "cylinder", "--motion", "figure-eight", "--pos-noise", "0.005", "--force-noise", "0.3"];
    let logs: Vec<_> = ["mujoco", "mujoco-py"]
        .iter()
        .map(|sim| {
            let out = fresh_dir(sim);
            summary_of(&inhand_run(&[&["--sim", sim][..], &args].concat(), &out));
            let log = inhand_recorder::read_log(&out.join("episode.log")).unwrap();
            std::fs::remove_dir_all(out).unwrap();
            log
        })
        .collect();
    let (rust, python) = (&logs[0], &logs[1]);
    assert_eq!(rust.records.len(), python.records.len());
    for (a, b) in rust.records.iter().zip(&python.records) {
        let seq = a.state.header.seq;
        // Everything but the headers' wall-clock times.
        let (mut ta, mut tb) = (a.truth, b.truth);
        (ta.header, tb.header) = (FrameHeader::ZERO, FrameHeader::ZERO);
        assert_eq!(format!("{ta:?}"), format!("{tb:?}"), "ground truth at cycle {seq}");
        assert_eq!(a.state.joint_angles_rad, b.state.joint_angles_rad, "joints at cycle {seq}");
        assert_eq!(format!("{:?}", a.state.fingertips), format!("{:?}", b.state.fingertips), "tips at cycle {seq}");
        assert_eq!(format!("{:?}", a.sensed.object_pose_palm), format!("{:?}", b.sensed.object_pose_palm));
        assert_eq!(a.command.map(|c| c.target_joint_angles_rad), b.command.map(|c| c.target_joint_angles_rad));
    }
}

/// The shared command filter on both hosts: corrupt commands are counted, never applied, and
/// the episode still succeeds.
#[test]
fn mujoco_holds_through_corrupt_commands_and_counts_them_on_both_hosts() {
    if rust_mujoco() {
        bridge_engine::holds_through_corrupt_commands_and_counts_them("mujoco");
    }
    if python_mujoco() {
        bridge_engine::holds_through_corrupt_commands_and_counts_them("mujoco-py");
    }
}

/// MuJoCo in Rust keeps wall-clock time as rapier does: the default episode held at 1 kHz,
/// its deadline misses counted.
#[test]
fn mujoco_in_rust_holds_the_default_episode_in_real_time() {
    if !rust_mujoco() {
        return;
    }
    let out = fresh_dir("mujocort");
    let summary = summary_of(&inhand_run(&["--sim", "mujoco", "--realtime"], &out));
    assert!(summary.outcome.success, "{summary:?}");
    let log = inhand_recorder::read_log(&out.join("episode.log")).unwrap();
    let last = log.records.last().unwrap().truth;
    assert!(u64::from(last.deadline_misses) < summary.outcome.cycles / 10, "{last:?}");
    assert!(summary.wall_s >= summary.outcome.sim_time_s * 0.95, "{summary:?}");
    std::fs::remove_dir_all(out).unwrap();
}

/// An environment without MuJoCo (here: the bridge's Python with its site-packages off) is
/// named, with the command that sets it up, and the run ends with bad input.
#[test]
fn a_bridge_environment_without_mujoco_names_the_command_that_sets_it_up() {
    if !python_mujoco() {
        return;
    }
    let out = fresh_dir("nomujoco");
    let wrapper = out.join("python-without-site");
    let python = inhand_launcher::bridge::locate().python;
    std::fs::write(&wrapper, format!("#!/bin/sh\nexec {} -S \"$@\"\n", python.display())).unwrap();
    std::fs::set_permissions(&wrapper, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
    let run_out = out.join("run");
    let output = Command::new(binary("inhand"))
        .args(["run", "--sim", "mujoco-py", "--out", run_out.to_str().unwrap()])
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
fn real_time_on_mujoco_in_python_is_refused_before_anything_starts() {
    if !python_mujoco() {
        return;
    }
    bridge_engine::real_time_is_refused_before_anything_starts("mujoco-py", "bridge-mujoco steps in lockstep only");
}

#[test]
fn the_python_mujoco_process_refuses_a_peer_of_another_frame_version_naming_both() {
    if !python_mujoco() {
        return;
    }
    bridge_engine::refuses_a_peer_of_another_frame_version_naming_both("mujoco-py", "bridge-mujoco");
}
