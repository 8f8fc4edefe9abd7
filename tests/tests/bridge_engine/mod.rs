//! What every engine must do the same way, as one check each for `pybullet.rs` and
//! `mujoco.rs` to call with their `--sim` (the command filter's check holds for the Rust
//! MuJoCo host too).

use inhand_frames::validate::RejectCounts;
use inhand_tests::{SHORT_CYCLES, binary, fresh_dir, inhand_run, short_config, summary_of};
use std::process::Command;

/// The shared command filter in a real run on `sim`: corrupt commands are counted (one every
/// 100 cycles from the first, as the Rust simulator counts them), never applied (the joints
/// hold their last targets), and the episode still succeeds.
pub fn holds_through_corrupt_commands_and_counts_them(sim: &str) {
    type Count = fn(&RejectCounts) -> u64;
    let counters: [(&str, Count); 2] =
        [("nan-command", |c| c.non_finite), ("out-of-range-command", |c| c.out_of_range)];
    for (fault, counter) in counters {
        let out = fresh_dir(&format!("{sim}fault"));
        let config = short_config();
        let args = ["--sim", sim, "--motion", "rotate-y", "--inject-fault", fault, "--config"];
        let summary = summary_of(&inhand_run(&[&args[..], &[config.to_str().unwrap()]].concat(), &out));
        let counts = summary.rejected.simulator_commands.expect("the bridge reports its counts");
        assert_eq!(counter(&counts), SHORT_CYCLES / 100, "{sim} {fault}: {summary:?}");
        let outcome = &summary.outcome;
        assert!(outcome.success && outcome.max_tracking_error_ratio < 0.2, "{sim} {fault}: {summary:?}");
        std::fs::remove_dir_all(out).unwrap();
    }
}

/// `inhand run --sim SIM --realtime` is bad input, refused before anything starts, with a
/// last line that contains `message`.
pub fn real_time_is_refused_before_anything_starts(sim: &str, message: &str) {
    let out = fresh_dir(&format!("{sim}realtime"));
    let output = Command::new(binary("inhand"))
        .args(["run", "--sim", sim, "--realtime", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(stderr.lines().last().unwrap().contains(message), "{stderr}");
    assert!(!out.join("episode.log").exists(), "nothing started");
    std::fs::remove_dir_all(out).unwrap();
}

/// The bridge started by hand on `sim`, beside a peer of frame version 1, exits with the
/// layout-mismatch status and names itself (`process`) and both layouts.
pub fn refuses_a_peer_of_another_frame_version_naming_both(sim: &str, process: &str) {
    let run_id = inhand_tests::run_id(&format!("{sim}old"));
    let old = inhand_tests::OldPeer::hold(&run_id);
    let bridge = inhand_launcher::bridge::locate();
    let out = fresh_dir(&format!("{sim}old"));
    let output = Command::new(&bridge.python)
        .args(["-m", "bridge_pybullet", "--sim", sim, "--run-id", &run_id, "--out", out.to_str().unwrap()])
        .args(["--inhand", binary("inhand").to_str().unwrap(), "--startup-timeout-ms", "2000"])
        .env("PYTHONPATH", &bridge.package_dir)
        .output()
        .unwrap();
    drop(old);
    let stderr = String::from_utf8_lossy(&output.stderr);
    // The exit status says what kind of failure it was, as every component's does.
    assert_eq!(
        output.status.code(),
        Some(i32::from(inhand_runtime::exit::ExitKind::LayoutMismatch.code())),
        "{stderr}"
    );
    let error = stderr.lines().last().unwrap();
    assert!(error.starts_with(&format!("{process}: error: frame layout mismatch")), "{error}");
    assert!(
        error.contains("inhand.SimState.v4 (416 bytes, align 8)")
            && error.contains("inhand.SimState.v1 (392 bytes, align 8)"),
        "{error}"
    );
    std::fs::remove_dir_all(out).ok();
}
