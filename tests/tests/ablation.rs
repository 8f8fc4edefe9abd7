//! The paper preset and `inhand ablate` end to end (one run per level, short episodes): the
//! preset prints and runs as the paper's controller with the step, every row's sweeps name
//! their controller and reference, the rates are the paper's formula and the one over all
//! runs with intervals that hold them, and the friction map has every cell with its geometry.

use inhand_tests::{binary, fresh_dir, inhand_run, inhand_short_json, json_of, short_config};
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
    let summary = json_of(&inhand_run(
        &["--preset", "paper", "--object", "sphere", "--config", short_config().to_str().unwrap()],
        &out,
    ));
    assert_eq!(summary["preset"], "paper");
    assert_eq!(summary["reference"], "step");
    assert!(summary["orientation_drift_rad"].as_f64().is_some(), "{summary}");
    assert!(summary["contacts_lost"].as_u64().is_some(), "{summary}");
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
