//! Bad frames on real processes: NaN values, out-of-range joint targets, repeated frames and
//! frames of another run, injected every 100 cycles from the first (`--inject-fault`), are
//! rejected and counted by the component that receives them, never applied: the episode
//! still succeeds, as precisely as without them. (The component's answers to each kind of
//! frame are unit-tested through the in-memory runtime; this is the same across processes.)

use inhand_tests::{SHORT_CYCLES, fresh_dir, inhand_run, short_config, summary_of};

/// The summary of one short run with `fault` injected.
fn with_fault(fault: &str) -> serde_json::Value {
    let out = fresh_dir(fault);
    let config = short_config();
    let config = config.to_str().unwrap();
    let args = ["--motion", "rotate-y", "--inject-fault", fault, "--inject-every", "100", "--config", config];
    let summary = summary_of(&inhand_run(&args, &out));
    std::fs::remove_dir_all(&out).ok();
    summary
}

fn nonzero(counts: &serde_json::Value) -> Vec<(String, u64)> {
    counts.as_object().unwrap().iter().map(|(k, v)| (k.clone(), v.as_u64().unwrap())).filter(|(_, v)| *v > 0).collect()
}

#[test]
fn bad_frames_are_rejected_counted_and_never_applied() {
    let clean = with_fault("none");
    assert!(nonzero(&clean["rejected"]["controller_inputs"]).is_empty(), "{clean}");
    assert!(nonzero(&clean["rejected"]["simulator_commands"]).is_empty(), "{clean}");
    assert_eq!(clean["rejected"]["held_commands"], 0);
    let clean_error = clean["max_tracking_error_ratio"].as_f64().unwrap();

    // 1100 cycles: faults at cycles 0, 100 … 1000; a foreign copy of the last state too (the
    // controller reads nothing after the last state, so a repeat of it is never seen).
    let every = SHORT_CYCLES / 100;
    let cases = [
        ("nan-state", "controller_inputs", "non_finite", every),
        ("foreign-state", "controller_inputs", "other_run", every + 1),
        ("repeat-state", "controller_inputs", "repeats", every),
        ("nan-command", "simulator_commands", "non_finite", every),
        ("out-of-range-command", "simulator_commands", "out_of_range", every),
    ];
    for (fault, counter, reason, expected) in cases {
        let summary = with_fault(fault);
        assert_eq!(summary["success"], true, "{fault}: {summary}");
        assert_eq!(nonzero(&summary["rejected"][counter]), vec![(reason.to_string(), expected)], "{fault}: {summary}");
        // A rejected sensed state is answered by holding the last targets, once per fault.
        let held = if fault == "nan-state" { every } else { 0 };
        assert_eq!(summary["rejected"]["held_commands"], held, "{fault}");
        let error = summary["max_tracking_error_ratio"].as_f64().unwrap();
        assert!((error - clean_error).abs() < 0.01, "{fault}: tracking {error} against {clean_error} without faults");
    }
}
