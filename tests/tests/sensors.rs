//! The sensor models end to end: `--sensor` is recorded with the table the injector ran (the
//! flags' white noise over the preset's), and a sensor sweep writes each level's config file
//! and its swept value.

use inhand_tests::{fresh_dir, inhand_run, inhand_short_json, json_of, short_config};

#[test]
fn a_sensor_preset_is_run_and_recorded() {
    let out = fresh_dir("sensor");
    let short = short_config();
    let summary =
        json_of(&inhand_run(&["--sensor", "paper", "--object", "sphere", "--config", short.to_str().unwrap()], &out));
    assert_eq!(summary["sensor"], "paper");
    assert_eq!(summary["sensing"]["tactel_pitch_m"], 0.003);
    assert_eq!(summary["sensing"]["contact_threshold_n"], 0.05);
    assert_eq!(summary["pos_noise_m"], 0.005, "the sensor's white noise is the episode's");
    // A flag sets the white noise over the sensor's.
    let flagged = json_of(&inhand_run(
        &["--sensor", "paper", "--pos-noise", "0.001", "--object", "sphere", "--config", short.to_str().unwrap()],
        &out,
    ));
    assert_eq!(flagged["pos_noise_m"], 0.001);
    assert_eq!(flagged["sensing"]["position_sigma_m"], 0.001);
    assert_eq!(flagged["sensing"]["correlation_time_s"], 0.05);
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn a_sensor_sweep_writes_each_levels_config_and_swept_value() {
    let out = fresh_dir("sensor-sweep");
    let report = inhand_short_json(&["sweep", "--exp", "dropout", "--runs", "1", "--jobs", "2"], &out);
    assert_eq!(report["exp"], "dropout");
    let levels = report["levels"].as_array().unwrap();
    assert_eq!(levels.len(), 10);
    for (k, level) in levels.iter().enumerate() {
        let p = 0.01 * (k + 1) as f64;
        assert!((level["swept"].as_f64().unwrap() - 100.0 * p).abs() < 1e-9, "{level}");
        assert_eq!(level["sensing"][0][0], "dropout_probability");
        assert!((level["sensing"][0][1].as_f64().unwrap() - p).abs() < 1e-12);
        let file = out.join("configs").join(format!("level-{:02}.toml", k + 1));
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(text.contains("dropout_probability") && text.contains("motion_s = 0.3"), "{text}");
        let summary = out.join(format!("level-{:02}", k + 1)).join("run-01").join("summary.json");
        let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(summary).unwrap()).unwrap();
        assert!((summary["sensing"]["dropout_probability"].as_f64().unwrap() - p).abs() < 1e-12);
    }
    std::fs::remove_dir_all(&out).ok();
}
