//! Runs are isolated: eight episodes started at the same time, each under its own run id, give
//! the very summaries they give one at a time; and a process of another user cannot reach a
//! run's shared memory.

use inhand_tests::{Summary, binary, comparable, fresh_dir, inhand_run, summary_of};
use std::os::unix::process::CommandExt;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const PARALLEL: usize = 8;

fn episode_args(k: usize) -> Vec<String> {
    let object = ["cylinder", "sphere", "box"][k % 3];
    let motion = ["translate-y", "rotate-y"][k % 2];
    let config = inhand_tests::short_config().display().to_string();
    ["--object", object, "--motion", motion, "--pos-noise", "0.003", "--force-noise", "0.2", "--config", &config]
        .iter()
        .map(|s| s.to_string())
        .chain(["--seed".to_string(), (10 + k).to_string()])
        .collect()
}

fn run(k: usize) -> Summary {
    let out = fresh_dir(&format!("iso{k}"));
    let args = episode_args(k);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let summary = comparable(summary_of(&inhand_run(&args, &out)));
    std::fs::remove_dir_all(out).unwrap();
    summary
}

#[test]
fn parallel_runs_give_the_summaries_of_sequential_ones() {
    let parallel: Vec<Summary> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..PARALLEL).map(|k| s.spawn(move || run(k))).collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (k, summary) in parallel.iter().enumerate() {
        assert_eq!(summary, &run(k), "episode {k} differs when run beside others");
    }
}

#[test]
#[ignore = "needs root to start a probe as user nobody: .ci/run runs it (cargo test -- --ignored)"]
fn another_user_cannot_reach_a_runs_shared_memory() {
    // SAFETY: geteuid(2) has no preconditions.
    assert_eq!(unsafe { libc::geteuid() }, 0, "needs root to start a probe as user nobody");
    // The checkout may sit where nobody cannot go (a 0700 home, a mktemp -d folder): the probe
    // runs from a copy in a directory everyone can enter.
    let probe = probe_copy();
    let out = fresh_dir("probe");
    let run_id = inhand_tests::run_id("probe");
    let run = Command::new(binary("inhand"))
        .args(["run", "--motion", "figure-eight", "--run-id", &run_id, "--out", out.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while std::fs::metadata(out.join("episode.log")).map_or(0, |m| m.len()) < 100_000 {
        assert!(started.elapsed() < Duration::from_secs(60), "the episode never started");
        std::thread::sleep(Duration::from_millis(10));
    }
    // The same probe as root reaches the run: it does test something.
    let as_root = Command::new(&probe).args([&run_id, "0"]).output().unwrap();
    let as_nobody = Command::new(&probe).args([&run_id, "0"]).uid(65534).gid(65534).output().unwrap();
    let finished = run.wait_with_output().unwrap();
    assert!(finished.status.success());
    assert_eq!(as_root.status.code(), Some(3), "root reaches the run: {}", String::from_utf8_lossy(&as_root.stdout));
    assert_eq!(
        as_nobody.status.code(),
        Some(0),
        "nobody reached: {}{}",
        String::from_utf8_lossy(&as_nobody.stdout),
        String::from_utf8_lossy(&as_nobody.stderr)
    );
    std::fs::remove_dir_all(out).ok();
    std::fs::remove_dir_all(probe.parent().unwrap()).ok();
}

/// The isolation probe copied into a fresh directory of /tmp that every user may enter.
fn probe_copy() -> std::path::PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let dir = std::path::Path::new("/tmp").join(inhand_tests::run_id("probe-bin"));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
    let probe = dir.join("isolation_probe");
    std::fs::copy(binary("isolation_probe"), &probe).unwrap();
    std::fs::set_permissions(&probe, std::fs::Permissions::from_mode(0o755)).unwrap();
    probe
}

#[test]
fn a_peer_of_another_frame_version_is_refused_with_both_versions_named() {
    let run_id = inhand_tests::run_id("old");
    let old = inhand_tests::OldPeer::hold(&run_id);
    let out = fresh_dir("old");
    let output = Command::new(binary("inhand"))
        .args(["run", "--run-id", &run_id, "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    drop(old);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    let error = stderr.lines().last().unwrap();
    assert!(error.contains("frame layout mismatch"), "{stderr}");
    assert!(
        error.contains("inhand.SimState.v1 (392 bytes") && error.contains("inhand.SimState.v4 (416 bytes"),
        "{error}"
    );
    std::fs::remove_dir_all(out).ok();
}
