//! A component that dies ends the run with an error naming it and a non-zero exit, leaving a
//! readable log; bad input starts nothing.

use inhand_tests::{Failure, binary, fresh_dir};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Child processes of `parent` whose command name starts with `name`.
fn children_named(parent: u32, name: &str) -> Vec<u32> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else { continue };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else { continue };
        // pid (comm) state ppid ...
        let (Some(open), Some(close)) = (stat.find('('), stat.rfind(')')) else { continue };
        let comm = &stat[open + 1..close];
        let ppid: u32 = stat[close + 2..].split_whitespace().nth(1).and_then(|p| p.parse().ok()).unwrap_or(0);
        if ppid == parent && (name.starts_with(comm) || comm.starts_with(name)) {
            found.push(pid);
        }
    }
    found
}

/// Kills `victim` once its episode is under way and checks what the run leaves: an error
/// naming it within 2 s (the peer timeout is 20 s: only dead-node detection is that quick), a
/// readable log up to the fault, a `component_died` summary, and no dead node of the run.
fn kill_mid_episode(victim: &str, realtime: bool) {
    kill_mid_episode_on(victim, realtime, "rapier");
}

/// As [`kill_mid_episode`], on the simulator `sim` (the bridge's engines run as `python`).
fn kill_mid_episode_on(victim: &str, realtime: bool, sim: &str) {
    let out = fresh_dir("kill");
    let run_id = inhand_tests::run_id("kill");
    let started = Instant::now();
    let mut args = vec!["run", "--out", out.to_str().unwrap(), "--run-id", &run_id, "--peer-timeout-ms", "20000"];
    if realtime {
        args.push("--realtime");
    }
    args.extend(["--sim", sim]);
    let mut run =
        Command::new(binary("inhand")).args(&args).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    // Wait until the episode is under way (the log grows), then kill.
    let log = out.join("episode.log");
    while std::fs::metadata(&log).map_or(0, |m| m.len()) < 200_000 {
        if run.try_wait().unwrap().is_some() {
            let stderr = String::from_utf8_lossy(&run.wait_with_output().unwrap().stderr).into_owned();
            panic!("the {sim} run ended before the kill: {stderr}");
        }
        assert!(started.elapsed() < Duration::from_secs(60), "the episode never started");
        std::thread::sleep(Duration::from_millis(5));
    }
    let pids = children_named(run.id(), if victim.starts_with("bridge-") { "python" } else { victim });
    assert_eq!(pids.len(), 1, "one {victim} process");
    // SAFETY: kill(2) on a process the launcher under test started.
    unsafe { libc::kill(pids[0] as i32, libc::SIGKILL) };
    let killed = Instant::now();
    let output = run.wait_with_output().unwrap();
    let took = killed.elapsed();
    let what = format!("{victim}{}", if realtime { " in real time" } else { "" });
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{what}");
    assert!(stderr.lines().last().unwrap().contains(victim), "{what}: {stderr}");
    assert!(took < Duration::from_secs(2), "{what}: the run took {took:?} to end");
    let contents = inhand_recorder::read_log(&log).unwrap();
    assert!(contents.records.len() > 100, "{what}: {} records", contents.records.len());
    let summary = inhand_tests::read_summary(&out);
    assert_eq!(summary.outcome.failure, Some(Failure::ComponentDied), "{what}");
    assert!(summary.outcome.cycles > 100, "{what}: {summary:?}");
    let dead = inhand_runtime::transport::dead_components::<iceoryx2::prelude::ipc::Service>(&run_id).unwrap();
    assert!(dead.is_empty(), "{what}: dead nodes left behind: {dead:?}");
    std::fs::remove_dir_all(out).unwrap();
}

#[test]
fn any_component_killed_mid_episode_ends_the_run_within_two_seconds_naming_it() {
    for victim in ["inhand-sim-rapier", "inhand-noise", "inhand-controller", "inhand-recorder"] {
        kill_mid_episode(victim, false);
    }
}

#[test]
fn any_component_killed_in_real_time_ends_the_run_within_two_seconds_naming_it() {
    for victim in ["inhand-sim-rapier", "inhand-noise", "inhand-controller", "inhand-recorder"] {
        kill_mid_episode(victim, true);
    }
}

#[test]
fn any_component_of_a_pybullet_run_killed_mid_episode_ends_it_within_two_seconds_naming_it() {
    if !inhand_tests::python_env(&inhand_launcher::bridge::locate().python, "bash scripts/setup-bridge.sh") {
        return;
    }
    for victim in ["bridge-pybullet", "inhand-noise", "inhand-controller", "inhand-recorder"] {
        kill_mid_episode_on(victim, false, "pybullet");
    }
}

#[test]
fn the_python_mujoco_process_killed_mid_episode_ends_the_run_within_two_seconds_naming_it() {
    if !inhand_tests::python_env(&inhand_launcher::bridge::locate().python, "bash scripts/setup-bridge.sh") {
        return;
    }
    kill_mid_episode_on("bridge-mujoco", false, "mujoco-py");
}

/// The Rust MuJoCo host, in real time (its lockstep episode is over in a tenth of a second).
#[test]
fn the_rust_mujoco_process_killed_mid_episode_ends_the_run_within_two_seconds_naming_it() {
    if !inhand_tests::rust_mujoco() {
        return;
    }
    kill_mid_episode_on("inhand-sim-mujoco", true, "mujoco");
}

#[test]
fn bad_input_starts_no_process() {
    let out = fresh_dir("bad");
    for args in [
        vec!["run", "--object", "teapot"],
        vec!["run", "--motion", "spin"],
        vec!["run", "--pos-noise", "-0.1"],
        vec!["run", "--force-noise", "nan"],
        vec!["run", "--object", "/nonexistent.toml"],
        vec!["run", "--run-id", "has/slash"],
        vec!["run", "--run-id", "a-run-id-far-longer-than-forty-characters-is-refused"],
        vec!["run", "--seed", "-1"],
        vec!["run", "--sim", "gazebo"],
        vec!["run", "--peer-timeout-ms", "x"],
        vec!["run", "--realtime", "--rate", "0"],
        vec!["run", "--realtime", "--rate", "inf"],
        vec!["run", "--rate", "500"],
        vec!["run", "--inject-fault", "gremlins"],
        vec!["run", "--inject-every", "0"],
        vec!["run", "--config", "/nonexistent.toml"],
        vec!["run", "--unknown-flag"],
        vec!["sweep", "--exp", "exp3"],
        vec!["sweep", "--exp", "exp1", "--runs", "0"],
        vec!["sweep", "--exp", "exp1", "--jobs", "0"],
        vec!["report", "--runs", "0"],
        vec!["crossval", "--engines", "rapier,rapier"],
        vec!["crossval", "--engines", "gazebo,rapier"],
        vec!["bench", "latency", "--cycles", "10"],
    ] {
        let output = Command::new(binary("inhand")).args(&args).arg("--out").arg(&out).output().unwrap();
        let stderr = String::from_utf8(output.stderr).unwrap();
        assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
        // clap adds a usage line and a help hint; the error itself is the first line.
        let first = stderr.trim().lines().next().unwrap_or("");
        assert!(first.starts_with("error:") || first.starts_with("inhand: error:"), "{args:?}: {stderr}");
    }
    // Nothing ran: no log was started.
    assert!(!out.join("episode.log").exists());
    std::fs::remove_dir_all(out).unwrap();
}
