//! A component that dies ends the run with an error naming it and a non-zero exit, leaving a
//! readable log; bad input starts nothing.

use inhand_tests::{binary, fresh_dir};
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
        if ppid == parent && name.starts_with(comm) {
            found.push(pid);
        }
    }
    found
}

#[test]
fn a_killed_controller_ends_the_run_naming_it() {
    let out = fresh_dir("kill");
    let started = Instant::now();
    let run = Command::new(binary("inhand"))
        .args(["run", "--out", out.to_str().unwrap(), "--peer-timeout-ms", "1000"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the episode is under way (the log grows), then kill the controller.
    let log = out.join("episode.log");
    while std::fs::metadata(&log).map_or(0, |m| m.len()) < 50_000 {
        assert!(started.elapsed() < Duration::from_secs(60), "the episode never started");
        std::thread::sleep(Duration::from_millis(20));
    }
    let controllers = children_named(run.id(), "inhand-controller");
    assert_eq!(controllers.len(), 1, "one controller process");
    unsafe { libc::kill(controllers[0] as i32, libc::SIGKILL) };
    let killed = Instant::now();
    let output = run.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    let error = stderr.lines().last().unwrap();
    assert!(error.contains("inhand-controller"), "{stderr}");
    assert!(killed.elapsed() < Duration::from_secs(10), "took {:?}", killed.elapsed());
    // The log up to the fault reads back, and the summary says a component died.
    let contents = inhand_services::recorder::log::read_log(&log).unwrap();
    assert!(contents.records.len() > 10);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["failure"], "component_died");
    std::fs::remove_dir_all(out).unwrap();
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
    ] {
        let output = Command::new(binary("inhand")).args(&args).arg("--out").arg(&out).output().unwrap();
        assert_eq!(output.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8(output.stderr).unwrap();
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    }
    // Nothing ran: no log was started.
    assert!(!out.join("episode.log").exists());
    std::fs::remove_dir_all(out).unwrap();
}
