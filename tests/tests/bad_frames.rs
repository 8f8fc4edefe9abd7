//! Bad frames on real processes: NaN values, out-of-range joint targets, repeated frames and
//! frames of another run, injected every 100 cycles from the first (`--inject-fault`), are
//! rejected and counted by the component that receives them, never applied: the episode
//! still succeeds, as precisely as without them. (The component's answers to each kind of
//! frame are unit-tested through the in-memory runtime; this is the same across processes.)

use inhand_frames::validate::RejectCounts;
use inhand_tests::{SHORT_CYCLES, Summary, fresh_dir, inhand_run, short_config, summary_of};

/// The summary of one short run with `fault` injected.
fn with_fault(fault: &str) -> Summary {
    let out = fresh_dir(fault);
    let config = short_config();
    let config = config.to_str().unwrap();
    let args = ["--motion", "rotate-y", "--inject-fault", fault, "--inject-every", "100", "--config", config];
    let summary = summary_of(&inhand_run(&args, &out));
    std::fs::remove_dir_all(&out).ok();
    summary
}

#[test]
fn bad_frames_are_rejected_counted_and_never_applied() {
    let none = Some(RejectCounts::default());
    let clean = with_fault("none");
    assert_eq!((clean.rejected.controller_inputs, clean.rejected.simulator_commands), (none, none), "{clean:?}");
    assert_eq!(clean.rejected.held_commands, 0);
    let clean_error = clean.outcome.max_tracking_error_ratio;

    // 1100 cycles: faults at cycles 0, 100 … 1000; a foreign copy of the last state too (the
    // controller reads nothing after the last state, so a repeat of it is never seen).
    let every = SHORT_CYCLES / 100;
    let counts = |f: fn(&mut RejectCounts) -> &mut u64, n: u64| {
        let mut counts = RejectCounts::default();
        *f(&mut counts) = n;
        Some(counts)
    };
    let cases = [
        ("nan-state", counts(|c| &mut c.non_finite, every), none),
        ("foreign-state", counts(|c| &mut c.other_run, every + 1), none),
        ("repeat-state", counts(|c| &mut c.repeats, every), none),
        ("nan-command", none, counts(|c| &mut c.non_finite, every)),
        ("out-of-range-command", none, counts(|c| &mut c.out_of_range, every)),
    ];
    for (fault, controller_inputs, simulator_commands) in cases {
        let summary = with_fault(fault);
        assert!(summary.outcome.success, "{fault}: {summary:?}");
        let rejected = &summary.rejected;
        assert_eq!(
            (rejected.controller_inputs, rejected.simulator_commands),
            (controller_inputs, simulator_commands),
            "{fault}"
        );
        // A rejected sensed state is answered by holding the last targets, once per fault.
        let held = if fault == "nan-state" { every } else { 0 };
        assert_eq!(rejected.held_commands, held, "{fault}");
        let error = summary.outcome.max_tracking_error_ratio;
        assert!((error - clean_error).abs() < 0.01, "{fault}: tracking {error} against {clean_error} without faults");
    }
}
