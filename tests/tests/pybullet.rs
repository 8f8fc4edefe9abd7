//! The PyBullet bridge in the simulator's place: the same controller and noise injector, the
//! same frames and lockstep protocol, a second physics engine. Needs the bridge's Python
//! environment (`bash scripts/setup-bridge.sh`; `scripts/test.sh` runs it first).

mod bridge_engine;

use inhand_tests::{Summary, binary, comparable, fresh_dir, inhand_run, json_of, short_config, summary_of};
use std::process::Command;

#[test]
fn pybullet_translates_the_cylinder_within_the_papers_bound() {
    if !inhand_tests::python_env(&inhand_launcher::bridge::locate().python, "bash scripts/setup-bridge.sh") {
        return;
    }
    let out = fresh_dir("pybullet");
    let summary =
        summary_of(&inhand_run(&["--sim", "pybullet", "--object", "cylinder", "--motion", "translate-y"], &out));
    let outcome = &summary.outcome;
    assert_eq!(summary.sim, "pybullet", "{summary:?}");
    assert!(outcome.success && outcome.max_tracking_error_ratio < 0.2, "{summary:?}");
    let log = inhand_recorder::read_log(&out.join("episode.log")).unwrap();
    assert_eq!(log.header.sim, "pybullet");
    assert_eq!(log.records.len() as u64, outcome.cycles + 1);
    inhand_tests::assert_provenance(&summary, &out, "PyBullet");
    assert_eq!(summary.provenance.versions.engine.as_ref().unwrap().version, "3.2.7");
    // The bridge's command filter counted nothing: every command was for its cycle and sound.
    let filtered = summary.rejected.simulator_commands.expect("the bridge reports its counts");
    assert_eq!((filtered.repeats, filtered.non_finite), (0, 0), "{summary:?}");
    // Bullet in lockstep is deterministic too: its recorded commands, played to a fresh bridge,
    // move the object along the recorded trajectory to the bit; the controller replays them.
    let replay = |mode: &str| {
        json_of(
            &Command::new(binary("inhand")).args(["replay", out.to_str().unwrap(), mode, "--json"]).output().unwrap(),
        )
    };
    let open_loop = replay("--open-loop");
    assert_eq!(
        (open_loop["sim"].as_str(), open_loop["bit_exact"].as_bool()),
        (Some("pybullet"), Some(true)),
        "{open_loop}"
    );
    assert_eq!(replay("--controller")["bit_exact"], true);
    inhand_tests::assert_pictures_of(&out);
}

/// Lockstep makes a PyBullet episode deterministic, and two at once never see each other:
/// two parallel runs of the same noisy episode give the very same summary.
#[test]
fn parallel_pybullet_runs_of_one_episode_give_the_same_summary() {
    if !inhand_tests::python_env(&inhand_launcher::bridge::locate().python, "bash scripts/setup-bridge.sh") {
        return;
    }
    let config = short_config().display().to_string();
    let runs: Vec<_> = (0..2)
        .map(|_| {
            let config = config.clone();
            std::thread::spawn(move || {
                let out = fresh_dir("pydet");
                let args = ["--sim", "pybullet", "--object", "box", "--motion", "rotate-y", "--pos-noise", "0.002"];
                let args = [&args[..], &["--seed", "3", "--config", &config]].concat();
                let summary = summary_of(&inhand_run(&args, &out));
                std::fs::remove_dir_all(out).unwrap();
                comparable(summary)
            })
        })
        .collect();
    let summaries: Vec<Summary> = runs.into_iter().map(|r| r.join().unwrap()).collect();
    assert_eq!(summaries[0], summaries[1]);
    assert!(summaries[0].outcome.success, "{:?}", summaries[0]);
}

/// Every engine succeeds on the translations and rotations of the default episodes with the
/// same blind controller (it never learns which object, engine or friction model it holds), the
/// figure eight is reported for each, rapier's and MuJoCo's trajectories agree within 10 % of
/// the motion's scale in every episode, and crossval.json has the shape.
#[test]
fn crossval_runs_three_engines_on_the_default_episodes() {
    if !inhand_tests::python_env(&inhand_launcher::bridge::locate().python, "bash scripts/setup-bridge.sh") {
        return;
    }
    // The default engines include MuJoCo in Rust.
    if !inhand_tests::rust_mujoco() {
        return;
    }
    let out = fresh_dir("crossval");
    let output =
        Command::new(binary("inhand")).args(["crossval", "--out", out.to_str().unwrap(), "--json"]).output().unwrap();
    let report = json_of(&output);
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("crossval.json")).unwrap()).unwrap();
    assert_eq!(written, report);
    let engines = ["rapier", "pybullet", "mujoco"];
    assert_eq!(report["engines"], serde_json::json!(engines));
    let episodes = report["episodes"].as_array().unwrap();
    assert_eq!(episodes.len(), 9, "3 objects × translate-y, rotate-y, figure-eight");
    let stderr = String::from_utf8_lossy(&output.stderr);
    for e in episodes {
        let what = format!("{} {}", e["object"], e["motion"]);
        let runs = e["runs"].as_array().unwrap();
        let pairs = e["pairs"].as_array().unwrap();
        assert_eq!(runs.len(), 3, "{what}");
        assert_eq!(pairs.len(), 3, "{what}");
        let figure_eight = e["motion"] == "figure-eight";
        for (run, engine) in runs.iter().zip(engines) {
            assert_eq!(run["engine"], engine, "{what}");
            // The figure eight is reported for every engine; PyBullet may lose the cylinder's.
            let summary: Summary = serde_json::from_value(run["summary"].clone())
                .unwrap_or_else(|e| panic!("{what} {engine}: {e}: {}", run["error"]));
            assert_eq!(summary.sim, engine, "{what}");
            assert_eq!(summary.object, e["object"].as_str().unwrap(), "{what}");
            if !figure_eight || engine != "pybullet" {
                assert!(summary.outcome.success, "{what} {engine}: {stderr}");
            }
            let forces = &run["forces"];
            let total = forces["mean_total_n"].as_f64().unwrap();
            let per_finger: f64 =
                forces["mean_per_finger_n"].as_array().unwrap().iter().map(|f| f.as_f64().unwrap()).sum();
            assert!(total > 1.0 && (total - per_finger).abs() < 1e-6, "{what} {engine}: {forces}");
            assert!(run["cycles_per_s"].as_f64().unwrap() > 100.0, "{what} {engine}");
        }
        for pair in pairs {
            let max = pair["trajectory_diff_max_ratio"].as_f64().unwrap();
            let rms = pair["trajectory_diff_rms_ratio"].as_f64().unwrap();
            assert!(0.0 < rms && rms <= max, "{what} {}: {max} {rms}", pair["engines"]);
            if !figure_eight {
                assert!(max < 0.2, "{what} {}: {max}", pair["engines"]);
            }
        }
        // The rapier-MuJoCo pair is the second: the two soft-contact engines agree everywhere.
        assert_eq!(pairs[1]["engines"], serde_json::json!(["rapier", "mujoco"]));
        assert!(pairs[1]["trajectory_diff_max_ratio"].as_f64().unwrap() < 0.1, "{what}: {}", pairs[1]);
        // When one engine is the odd one out, it is the rigid-contact one.
        assert!(e["odd_one_out"].is_null() || e["odd_one_out"] == "pybullet", "{what}: {}", e["odd_one_out"]);
        let stem = format!("{}-{}", e["object"].as_str().unwrap(), e["motion"].as_str().unwrap());
        assert!(std::fs::metadata(out.join(format!("{stem}.svg"))).unwrap().len() > 1000, "{stem}.svg");
    }
    assert_eq!(report["successful"][0], 9, "rapier: {stderr}");
    assert_eq!(report["successful"][2], 9, "mujoco: {stderr}");
    std::fs::remove_dir_all(out).unwrap();
}

#[test]
fn a_missing_bridge_environment_names_the_command_that_sets_it_up() {
    let out = fresh_dir("nobridge");
    let output = Command::new(binary("inhand"))
        .args(["run", "--sim", "pybullet", "--out", out.to_str().unwrap()])
        .env("INHAND_PYTHON", "/nonexistent/python")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    let error = stderr.lines().last().unwrap();
    assert!(error.contains("/nonexistent/python") && error.contains("bash scripts/setup-bridge.sh"), "{error}");
    assert!(!out.join("episode.log").exists(), "nothing started");
    // crossval checks before its first (rapier) episode.
    let output = Command::new(binary("inhand"))
        .args(["crossval", "--out", out.to_str().unwrap()])
        .env("INHAND_PYTHON", "/nonexistent/python")
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("bash scripts/setup-bridge.sh"));
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0, "nothing started");
    std::fs::remove_dir_all(out).unwrap();
}

/// The bridge's command filter in a real run: corrupt commands are counted, never applied (the
/// joints hold their last targets), and the episode still succeeds.
#[test]
fn the_bridge_holds_through_corrupt_commands_and_counts_them() {
    if !inhand_tests::python_env(&inhand_launcher::bridge::locate().python, "bash scripts/setup-bridge.sh") {
        return;
    }
    bridge_engine::holds_through_corrupt_commands_and_counts_them("pybullet");
}

#[test]
fn real_time_on_pybullet_is_refused_before_anything_starts() {
    if !inhand_tests::python_env(&inhand_launcher::bridge::locate().python, "bash scripts/setup-bridge.sh") {
        return;
    }
    bridge_engine::real_time_is_refused_before_anything_starts("pybullet", "lockstep only");
}

#[test]
fn the_bridge_refuses_a_peer_of_another_frame_version_naming_both() {
    if !inhand_tests::python_env(&inhand_launcher::bridge::locate().python, "bash scripts/setup-bridge.sh") {
        return;
    }
    bridge_engine::refuses_a_peer_of_another_frame_version_naming_both("pybullet", "bridge-pybullet");
}
