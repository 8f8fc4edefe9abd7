//! The sensor models end to end: `--sensor` is recorded with the table the injector ran (the
//! flags' white noise over the preset's), and a sensor sweep writes each level's config file
//! and its swept value.

use inhand_tests::{Summary, fresh_dir, inhand_run, inhand_short_json, short_config, summary_of};

#[test]
fn a_sensor_preset_is_run_and_recorded() {
    let out = fresh_dir("sensor");
    let short = short_config();
    let summary = summary_of(&inhand_run(
        &["--sensor", "paper", "--object", "sphere", "--config", short.to_str().unwrap()],
        &out,
    ));
    assert_eq!(summary.sensor.as_deref(), Some("paper"));
    assert_eq!((summary.sensing.tactel_pitch_m, summary.sensing.contact_threshold_n), (0.003, 0.05));
    assert_eq!(summary.pos_noise_m, 0.005, "the sensor's white noise is the episode's");
    // A flag sets the white noise over the sensor's.
    let flagged = summary_of(&inhand_run(
        &["--sensor", "paper", "--pos-noise", "0.001", "--object", "sphere", "--config", short.to_str().unwrap()],
        &out,
    ));
    assert_eq!(flagged.pos_noise_m, 0.001);
    assert_eq!((flagged.sensing.position_sigma_m, flagged.sensing.correlation_time_s), (0.001, 0.05));
    // The realistic sensor: the fingertips' and the tracker's own timing, recorded.
    let realistic = summary_of(&inhand_run(
        &["--sensor", "realistic", "--object", "sphere", "--config", short.to_str().unwrap()],
        &out,
    ));
    assert_eq!(realistic.sensor.as_deref(), Some("realistic"));
    let sensing = &realistic.sensing;
    assert_eq!((sensing.tactile_rate_hz, sensing.tactile_latency_s), (100.0, 0.01));
    assert_eq!((sensing.pose_rate_hz, sensing.pose_latency_s), (30.0, 0.04));
    assert_eq!(sensing.dropout_fraction, 0.05);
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
        assert_eq!(level["sensing"][0][0], "dropout_fraction");
        assert!((level["sensing"][0][1].as_f64().unwrap() - p).abs() < 1e-12);
        let file = out.join("configs").join(format!("level-{:02}.toml", k + 1));
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(text.contains("dropout_fraction") && text.contains("motion_s = 0.3"), "{text}");
        let summary = out.join(format!("level-{:02}", k + 1)).join("run-01").join("summary.json");
        let sensing = Summary::read(&summary).unwrap().sensing;
        assert!((sensing.dropout_fraction - p).abs() < 1e-12);
        assert_eq!(sensing.dropout_burst_max_s, 0.02, "bursts of 1–20 ms");
    }
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn the_box_is_translated_under_the_realistic_sensor_within_the_bound() {
    // 100 Hz fingertips 10 ms late with 5 % of their samples lost, a 30 Hz tracker 40 ms late
    // with 1 mm of noise: the contact-state and pose estimators carry the grasp through.
    let out = fresh_dir("realistic");
    let summary = summary_of(&inhand_run(&["--sensor", "realistic", "--object", "box"], &out));
    assert!(summary.outcome.success, "{summary:?}");
    assert!(summary.outcome.max_tracking_error_ratio <= 0.2, "{summary:?}");
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn a_step_under_late_readings_is_held_by_the_ik_that_knows_the_limits() {
    // The whole 5 mm at once, 10 ms-late 100 Hz readings. Before the IK limited each step where
    // the joints are driven, this step lost the object without the contacts' speed bound and the
    // thumb's posture turn: the thumb's share of the motion was clamped away at THJ4's limit.
    // Now a DoF at its limit hands its share to the others, and the step is held with neither,
    // nor the turn off the limits; the default, all three, tracks within the bound.
    let out = fresh_dir("late-step");
    let none = out.join("none.toml");
    let keys = "late_contact_speed_m_s = 0.0\nnull_space_rate_rad_s = 0.0\nlimit_avoidance_rate_rad_s = 0.0\n";
    std::fs::write(&none, format!("[controller]\n{keys}")).unwrap();
    let args = ["--sensor", "realistic", "--reference", "step", "--pos-noise", "0.001", "--seed", "1000"];
    let default = summary_of(&inhand_run(&args, &out.join("default")));
    assert!(default.outcome.success && default.outcome.max_tracking_error_ratio <= 0.2, "{default:?}");
    let mut bare = args.to_vec();
    bare.extend(["--config", none.to_str().unwrap()]);
    let held = summary_of(&inhand_run(&bare, &out.join("none")));
    assert_eq!(held.outcome.failure, None, "{held:?}");
    assert!(held.outcome.success, "{held:?}");
    std::fs::remove_dir_all(&out).ok();
}
