//! The paper preset and `inhand ablate` end to end (one run per level, short episodes): the
//! preset prints and runs as the paper's controller with the step, every row's sweeps name
//! their controller and reference, the rates are the paper's formula and the one over all
//! runs with intervals that hold them, and the friction map has every cell with its geometry.

use inhand_tests::{binary, fresh_dir, inhand_run, inhand_short_json, json_of, short_config, summary_of};
use std::process::Command;

#[test]
fn the_paper_preset_prints_and_runs_as_the_papers_controller() {
    let output = Command::new(binary("inhand")).args(["config", "--preset", "paper"]).output().unwrap();
    assert!(output.status.success());
    let text = String::from_utf8(output.stdout).unwrap();
    for line in ["opposition_blend = 0.0", "min_fingertip_distance_m = 0.0", "contact_filter_s = 0.0"] {
        assert!(text.contains(line), "{line} missing from\n{text}");
    }
    assert!(text.contains("reference = \"step\""), "{text}");
    let out = fresh_dir("paper-preset");
    let summary = summary_of(&inhand_run(
        &["--preset", "paper", "--object", "sphere", "--config", short_config().to_str().unwrap()],
        &out,
    ));
    assert_eq!((summary.preset.as_str(), summary.reference.as_str()), ("paper", "step"));
    assert_eq!(summary.options.episode.settings.preset, inhand_model::config::Preset::Paper);
    assert!(summary.outcome.orientation_drift_rad.is_some(), "{summary:?}");
    std::fs::remove_dir_all(&out).ok();
}

fn rate_holds(rate: &serde_json::Value, successes: u64, runs: u64) {
    assert_eq!(rate["successes"], successes, "{rate}");
    assert_eq!(rate["runs"], runs, "{rate}");
    if runs == 0 {
        assert!(rate["rate"].is_null() && rate["ci95"].is_null(), "{rate}");
        return;
    }
    let r = rate["rate"].as_f64().unwrap();
    assert!((r - successes as f64 / runs as f64).abs() < 1e-12, "{rate}");
    let (lo, hi) = (rate["ci95"][0].as_f64().unwrap(), rate["ci95"][1].as_f64().unwrap());
    assert!(0.0 <= lo && lo <= r && r <= hi && hi <= 1.0 && hi - lo > 0.0, "{rate}");
}

#[test]
fn an_ablation_row_and_the_friction_map_report_what_they_ran() {
    let out = fresh_dir("ablate");
    let report = inhand_short_json(&["ablate", "--runs", "1", "--jobs", "2", "--variants", "paper"], &out);
    let rows = report["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 1);
    let row = &rows[0];
    assert_eq!((row["variant"].as_str(), row["preset"].as_str()), (Some("paper"), Some("paper")));
    assert!(row["change"].is_null());
    assert_eq!(row["episodes"], 20);
    let failures = row["failures"].as_object().unwrap();
    let grasp = failures["grasp"].as_u64().unwrap();
    let successes = row["successes"].as_u64().unwrap();
    rate_holds(&row["paper_rate"], successes, 20 - grasp);
    rate_holds(&row["rate_all_runs"], successes, 20);
    assert!(failures.contains_key("finger_collision"));
    for exp in ["exp1", "exp2"] {
        let sweep = &row[exp];
        assert_eq!((sweep["preset"].as_str(), sweep["reference"].as_str()), (Some("paper"), Some("step")), "{exp}");
        let written: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("paper").join(exp).join("sweep.json")).unwrap())
                .unwrap();
        assert_eq!(&written, sweep);
    }
    // The row's config file is the short timing over the paper preset, and valid.
    let config = out.join("configs").join("paper.toml");
    let check =
        Command::new(binary("inhand")).args(["config", "--preset", "paper", "--check"]).arg(&config).output().unwrap();
    assert!(check.status.success(), "{}", String::from_utf8_lossy(&check.stderr));
    assert!(String::from_utf8(check.stdout).unwrap().contains("motion_s = 0.3"));
    // The page has the measured row beside the paper's own, and the figures exist.
    let page = std::fs::read_to_string(out.join("ablation.md")).unwrap();
    assert!(page.contains("| paper | none |"), "{page}");
    assert!(page.contains("0.873 [0.82, 0.91] (158/181)"), "{page}");
    assert!(page.contains("Where the paper's planner works"), "{page}");
    for figure in ["ablation.svg", "map/map.svg"] {
        assert!(std::fs::metadata(out.join(figure)).unwrap().len() > 1000, "{figure}");
    }
    // Every map cell, for both controllers, with its outcome and the cone it is judged by.
    let cells = report["map"]["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 2 * 6 * 5);
    for cell in cells {
        assert!(!cell["outcome"].as_str().unwrap().is_empty(), "{cell}");
        let mu = cell["friction"].as_f64().unwrap();
        assert!((cell["cone_half_angle_deg"].as_f64().unwrap() - mu.atan().to_degrees()).abs() < 1e-9);
        if let Some(angles) = cell["force_normal_angle_deg"].as_array() {
            assert_eq!(angles.len(), 4);
            assert!(angles.iter().all(|a| (0.0..=180.0).contains(&a.as_f64().unwrap())), "{cell}");
        }
    }
    // The paper's centroid directions stand further off the normals than inhand's blend.
    let worst = |preset: &str| {
        let angles: Vec<f64> =
            cells.iter().filter(|c| c["preset"] == preset).filter_map(|c| c["worst_angle_deg"].as_f64()).collect();
        angles.iter().sum::<f64>() / angles.len() as f64
    };
    assert!(worst("paper") > worst("inhand") + 10.0, "paper {} inhand {}", worst("paper"), worst("inhand"));
    std::fs::remove_dir_all(&out).ok();
}

fn factorial(out: &std::path::Path, extra: &[&str]) -> std::process::Output {
    Command::new(binary("inhand"))
        .args(["ablate", "--factorial", "--engines", "rapier", "--cell-runs", "1", "--jobs", "2", "--config"])
        .arg(short_config())
        .args(extra)
        .arg("--out")
        .arg(out)
        .arg("--json")
        .output()
        .expect("inhand runs")
}

/// A row's outcome: what a part run and merged must give as the whole did.
fn outcome(row: &serde_json::Value) -> String {
    format!("{} {} {} {}", row["cell"], row["successes"], row["failures"], row["final_error_mean"])
}

#[test]
fn the_factorial_runs_every_cell_of_its_engines_and_merges_from_parts() {
    let root = fresh_dir("factorial");
    let whole = root.join("whole");
    let output = factorial(&whole, &[]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let report = json_of(&output);
    let rows = report["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 24, "2 readings × 2 force readings × 2 branch starts × 3 spreads on rapier");
    assert_eq!((report["pos_noise_m"].as_f64(), report["force_noise_n"].as_f64()), (Some(0.005), Some(0.3)));
    let mut collided = 0;
    for row in rows {
        assert_eq!(row["engine"], "rapier");
        assert_eq!(row["runs"], 1);
        let grasp = row["failures"]["grasp"].as_u64().unwrap();
        let successes = row["successes"].as_u64().unwrap();
        rate_holds(&row["rate_all_runs"], successes, 1);
        rate_holds(&row["paper_rate"], successes, 1 - grasp);
        // The cell's config sets its levels over the short timing.
        let config = std::fs::read_to_string(row["config_file"].as_str().unwrap()).unwrap();
        let reading = if row["reading"] == "offset" { "false" } else { "true" };
        assert!(config.contains(&format!("accumulate_targets = {reading}")), "{config}");
        let spread = row["spread"].as_str().unwrap().trim_end_matches("mm").parse::<f64>().unwrap() / 1000.0;
        assert!(config.contains(&format!("finger_spread_m = {spread}")), "{config}");
        assert!(config.contains("motion_s = 0.3"), "the base file's timing is kept: {config}");
        assert_eq!(row["replays_inexact"], 0, "{row}");
        // A collided run's first finger–finger contact, from its log: the step comes the
        // short timing's 0.1 s of stabilisation after the release.
        if row["failures"]["finger_collision"].as_u64().unwrap() > 0 {
            let after_release = row["first_collision_after_release_s"].as_f64().expect("timed from the log");
            let after_step = row["first_collision_after_step_s"].as_f64().unwrap();
            assert!((after_release - after_step - 0.1).abs() < 1e-9, "{row}");
            // The integrals come from replaying the log through the controller, which gave
            // every recorded command again; an integral is bounded by its limit.
            let share = row["integral_share"].as_f64().expect("the outer fingers' windup");
            assert!((0.0..=1.0).contains(&share), "{row}");
            collided += 1;
        }
    }
    assert!(collided > 0, "the accumulating cells collide on rapier");
    assert!(std::fs::read_to_string(whole.join("factorial.md")).unwrap().contains("| the paper (Vortex"));
    // Two parts, merged, are the whole.
    let parts: Vec<_> = (1..=2).map(|k| root.join(format!("part-{k}"))).collect();
    for (k, part) in parts.iter().enumerate() {
        let output = factorial(part, &["--shard", &format!("{}/2", k + 1)]);
        assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    }
    let merged = root.join("merged");
    let output = Command::new(binary("inhand"))
        .arg("merge")
        .args(&parts)
        .arg("--out")
        .arg(&merged)
        .arg("--json")
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let merged_rows: Vec<String> = json_of(&output)["rows"].as_array().unwrap().iter().map(outcome).collect();
    assert_eq!(merged_rows, rows.iter().map(outcome).collect::<Vec<_>>());
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn the_sensitivity_study_runs_each_change_over_the_nine_episodes_and_lists_its_flips() {
    // One key, rapier only, short episodes: its two changes and the preset, ideal and
    // realistic, nine episodes each; every change has its config file beside the tables.
    let out = fresh_dir("sensitivity");
    let args = ["ablate", "--sensitivity", "--keys", "grip_max_n", "--engines", "rapier", "--jobs", "2"];
    let report = inhand_short_json(&args, &out);
    assert_eq!(report["runs"], 3 * 2 * 9, "{report}");
    let changes = report["changes"].as_array().unwrap();
    assert_eq!(changes.len(), 2);
    for (change, factor) in changes.iter().zip([0.8, 1.2]) {
        assert_eq!((change["key"].as_str(), change["factor"].as_f64()), (Some("grip_max_n"), Some(factor)));
        let file = out.join("configs").join(format!("grip_max_n-x{factor}.toml"));
        let config = std::fs::read_to_string(&file).unwrap();
        assert!(config.contains(&format!("grip_max_n = {}", change["value"])), "{config}");
    }
    let conditions: Vec<_> = report["conditions"].as_array().unwrap().iter().map(|c| c["sensor"].clone()).collect();
    assert_eq!(conditions, [serde_json::Value::Null, serde_json::json!("realistic")]);
    // A flip is an episode whose holding differs from the preset's, one per episode at most.
    let held = report["baseline_held"].as_array().unwrap();
    assert_eq!(held.len(), 2);
    for flip in report["flips"].as_array().unwrap() {
        assert_eq!(flip["key"], "grip_max_n");
        assert!(flip["held_before"].is_boolean(), "{flip}");
    }
    assert!(report["flips"].as_array().unwrap().len() <= 2 * 2 * 9);
    for file in ["sensitivity.json", "sensitivity.md", "sensitivity.svg"] {
        assert!(std::fs::metadata(out.join(file)).unwrap().len() > 100, "{file}");
    }
    std::fs::remove_dir_all(&out).ok();
}
