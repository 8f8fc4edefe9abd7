//! `inhand` as a user runs it: the episode writes a summary with the fields tools rely on,
//! the same seed gives the same summary (lockstep determinism), and bad input is a one-line
//! error with exit code 2.

use inhand_recorder::Summary;
use inhand_runtime::RunOptions;
use std::process::Command;

fn inhand(args: &[&str]) -> std::process::Output {
    // The run's other processes are other packages' binaries: built first if missing (a bare
    // `cargo test --workspace` builds only some of them before the tests start).
    inhand_tests::bin_dir();
    Command::new(env!("CARGO_BIN_EXE_inhand")).args(args).output().expect("inhand runs")
}

fn run_summary(dir: &std::path::Path) -> serde_json::Value {
    let out =
        inhand(&["run", "--object", "cylinder", "--motion", "translate-y", "--out", dir.to_str().unwrap(), "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8(out.stdout).unwrap();
    let last: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(last, file);
    file
}

#[test]
fn an_episode_writes_its_summary_and_repeats_exactly() {
    let base = std::env::temp_dir().join(format!("inhand-cli-{}", std::process::id()));
    let first = run_summary(&base.join("a"));
    let second = run_summary(&base.join("b"));
    for key in [
        "sim",
        "object",
        "motion",
        "pos_noise_m",
        "force_noise",
        "seed",
        "success",
        "failure",
        "final_error_ratio",
        "max_tracking_error_ratio",
        "rms_tracking_error_ratio",
        "cycles",
        "sim_time_s",
        "wall_s",
    ] {
        assert!(first.get(key).is_some(), "summary lacks {key}");
    }
    // The same episode, apart from the wall time and the run's own id and directory.
    let episode = |summary: serde_json::Value| {
        let summary: Summary = serde_json::from_value(summary).expect("a summary");
        let options = RunOptions { run_id: None, out: None, ..summary.options.clone() };
        Summary { wall_s: 0.0, options, ..summary }
    };
    let (first, second) = (episode(first), episode(second));
    assert_eq!(first.outcome.cycles, 3000);
    assert_eq!(first, second, "the same seed must give the same episode");
    std::fs::remove_dir_all(base).unwrap();
}

fn assert_bad_input(args: &[&str], names: &str) {
    let out = inhand(args);
    assert_eq!(out.status.code(), Some(2), "{args:?}");
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(stderr.contains(names), "{stderr}");
}

#[test]
fn bad_input_is_a_one_line_error_with_exit_code_2() {
    assert_bad_input(&["run", "--object", "teapot"], "teapot");
    assert_bad_input(&["run", "--motion", "spin"], "spin");
    assert_bad_input(&["run", "--pos-noise", "-0.1"], "--pos-noise");
    assert_bad_input(&["run", "--object", "/nonexistent/obj.toml"], "/nonexistent/obj.toml");
    assert_bad_input(&["run", "--config", "/nonexistent/c.toml"], "/nonexistent/c.toml");
    assert_bad_input(&["config", "--check", "/nonexistent/c.toml"], "/nonexistent/c.toml");
}

#[test]
fn layout_json_lists_every_frame_with_its_fields() {
    let out = inhand(&["layout", "--json"]);
    assert!(out.status.success());
    let layout: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let frames: Vec<&str> = layout["types"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|t| t["is_frame"] == true)
        .map(|t| t["type_name"].as_str().unwrap())
        .collect();
    assert_eq!(
        frames,
        ["inhand.SimState.v4", "inhand.GroundTruth.v4", "inhand.JointCommand.v4", "inhand.RejectionReport.v4"]
    );
    let sim = layout["types"].as_array().unwrap().iter().find(|t| t["name"] == "SimState").unwrap();
    assert_eq!(sim["size"], 416);
    assert_eq!(sim["fields"][1]["name"], "joint_angles_rad");
    assert_eq!(sim["fields"][1]["offset"], 48);
}

#[test]
fn printed_config_is_a_valid_config_file() {
    let out = inhand(&["config"]);
    let path = std::env::temp_dir().join(format!("inhand-config-{}.toml", std::process::id()));
    std::fs::write(&path, &out.stdout).unwrap();
    let checked = inhand(&["config", "--check", path.to_str().unwrap()]);
    assert!(checked.status.success());
    assert_eq!(checked.stdout, out.stdout);
    std::fs::remove_file(path).unwrap();
}
