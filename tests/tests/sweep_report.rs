//! `inhand sweep` and `inhand report` end to end, with one run per level: the JSON has the
//! shape the issue fixes, the counts add up, the seeds are distinct, the figures exist, and
//! the report's page states measured figures next to the paper's.

use inhand_tests::{Summary, binary, fresh_dir, inhand_short_json, short_config};
use std::process::Command;

#[test]
fn a_sweep_reports_every_level_with_distinct_seeds_and_consistent_counts() {
    let out = fresh_dir("sweep");
    let printed = inhand_short_json(&["sweep", "--exp", "exp2", "--runs", "1", "--jobs", "2", "--seed", "7"], &out);
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(printed, written);
    assert_eq!(written["exp"], "exp2");
    let levels = written["levels"].as_array().unwrap();
    assert_eq!(levels.len(), 10);
    let mut seeds = Vec::new();
    let (mut successes, mut counted) = (0, 0);
    for (k, level) in levels.iter().enumerate() {
        assert_eq!(level["pos_noise_m"], 0.005);
        assert!((level["force_noise"].as_f64().unwrap() - 0.1 * (k + 1) as f64).abs() < 1e-9);
        assert_eq!(level["runs"], 1);
        // Every episode wrote its summary, under its own directory; the level counts it once,
        // in the one column its outcome belongs to.
        let summary = out.join(format!("level-{:02}", k + 1)).join("run-01").join("summary.json");
        let summary = Summary::read(&summary).unwrap();
        let outcome = &summary.outcome;
        assert_eq!(Some(summary.seed), level["seeds"][0].as_u64());
        assert_eq!(Some(summary.force_noise), level["force_noise"].as_f64());
        let failures = level["failures"].as_object().unwrap();
        let classes = ["grasp", "finger_collision", "surface_change", "object_lost", "timeout", "component_died"];
        assert_eq!(failures.len(), classes.len());
        for class in classes {
            let is_class = outcome.failure.is_some_and(|f| f.name() == class);
            assert_eq!(failures[class].as_u64().unwrap(), u64::from(is_class), "{class}: {summary:?}");
        }
        let ok = level["successes"].as_u64().unwrap();
        assert_eq!(ok, u64::from(outcome.success), "{summary:?}");
        let inaccurate = !outcome.success && outcome.failure.is_none();
        assert_eq!(level["inaccurate"].as_u64().unwrap(), u64::from(inaccurate), "{summary:?}");
        if inaccurate {
            assert!(outcome.final_error_ratio > 0.2, "{summary:?}");
        }
        let grasp = failures["grasp"].as_u64().unwrap();
        match level["success_rate"].as_f64() {
            Some(rate) => assert_eq!(rate, ok as f64 / (1 - grasp) as f64),
            None => assert_eq!(grasp, 1),
        }
        successes += ok;
        counted += 1 - grasp;
        seeds.extend(level["seeds"].as_array().unwrap().iter().map(|s| s.as_u64().unwrap()));
    }
    assert_eq!(seeds, (7..17).collect::<Vec<u64>>());
    if counted > 0 {
        assert_eq!(written["overall_success_rate"].as_f64().unwrap(), successes as f64 / counted as f64);
    }
    // The paper's step unless told otherwise; both rates, each over what it says it is over.
    assert_eq!((written["preset"].as_str(), written["reference"].as_str()), (Some("inhand"), Some("step")));
    assert_eq!(
        (written["paper_rate"]["successes"].as_u64(), written["paper_rate"]["runs"].as_u64()),
        (Some(successes), Some(counted))
    );
    assert_eq!(written["rate_all_runs"]["runs"], 10);
    for plot in ["outcomes.svg", "error_mean.svg", "error_variance.svg"] {
        let svg = std::fs::read_to_string(out.join(plot)).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("exp2"), "{plot}");
    }
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn the_report_is_made_from_scratch_with_the_papers_figures_beside_the_measured_ones() {
    let out = fresh_dir("report");
    let output = Command::new(binary("inhand"))
        .args(["report", "--runs", "1", "--config"])
        .arg(short_config())
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let page = std::fs::read_to_string(out.join("report.md")).unwrap();
    for needle in [
        "0.873 [0.82, 0.91] (158/181)",
        "below 20 %",
        "Worst maximum tracking error",
        "the **inhand** preset",
        "for the sweeps (the paper's: a step)",
        "Exp1 + Exp2, the paper's formula",
        "Exp1 + Exp2, over all runs",
        "exp1: paper's formula / all runs",
        "exp2: paper's formula / all runs",
        "![figure-eight]",
    ] {
        assert!(page.contains(needle), "the page lacks {needle:?}:\n{page}");
    }
    // 18 tracking episodes, each a row with its measured errors.
    let rows = page.lines().filter(|l| l.starts_with("| translate-y") || l.starts_with("| rotate-y")).count();
    let eights = page.lines().filter(|l| l.starts_with("| figure-eight")).count();
    assert_eq!((rows, eights), (12, 6));
    for figure in ["translate-y.svg", "rotate-y.svg", "figure-eight.svg", "exp1/outcomes.svg", "exp2/error_mean.svg"] {
        assert!(out.join(figure).is_file(), "{figure}");
    }
    std::fs::remove_dir_all(&out).ok();
}
