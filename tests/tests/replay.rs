//! Deterministic replay of recorded episodes: the controller, fed a log's sensed states,
//! answers with the recorded commands to the bit (and names the first cycle that differs after
//! a one-key change); a simulator driven by a log's commands moves the object along the
//! recorded trajectory to the bit (rapier, lockstep).

use inhand_tests::{binary, fresh_dir, inhand_run, json_of, summary_of};
use std::process::Command;

fn replay(args: &[&str]) -> std::process::Output {
    Command::new(binary("inhand")).arg("replay").args(args).output().expect("inhand runs")
}

#[test]
fn the_controller_replays_a_noisy_episode_bit_exactly_and_names_a_change() {
    let out = fresh_dir("replay-controller");
    // Noise and a sensor with memory make the sensed states far from the true ones.
    let args = ["--object", "sphere", "--motion", "rotate-y", "--pos-noise", "0.003", "--force-noise", "0.2"];
    summary_of(&inhand_run(&args, &out));
    let plot = out.join("replay.svg");
    let same = inhand_studies::replay::controller(&out, None, &plot).unwrap();
    assert!(same.bit_exact && same.first_difference.is_none(), "{same:?}");
    assert_eq!((same.commands, same.identical), (3000, 3000));
    assert!(!plot.exists(), "no plot without a difference");

    // One key, 1 % off: the CLI says where the commands part, and fails.
    let config = out.join("one-key.toml");
    std::fs::write(&config, "[controller]\nkp_force = 0.303\n").unwrap();
    let output = replay(&[out.to_str().unwrap(), "--controller", "--config", config.to_str().unwrap(), "--json"]);
    assert_eq!(output.status.code(), Some(1), "a difference fails the check");
    let stdout = String::from_utf8(output.stdout).unwrap();
    let differs: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    let first = &differs["first_difference"];
    let seq = first["seq"].as_u64().unwrap();
    // The force gain acts from the first contact on (the grasp closes until the fingers touch).
    assert!(seq > 0 && seq < 3000, "{differs}");
    assert_eq!(differs["identical"].as_u64(), Some(seq), "every command before it is identical");
    assert!(first["fields"].as_array().unwrap().contains(&"joint targets".into()));
    let largest = differs["max_target_difference_rad"].as_array().unwrap();
    assert!(largest.iter().any(|d| d.as_f64().unwrap() > 0.0));
    assert!(String::from_utf8(output.stderr).unwrap().contains(&format!("first difference at cycle {seq}")));
    assert!(std::fs::metadata(&plot).unwrap().len() > 1000, "the differences are plotted");

    // A key the controller does not read (the sensor's) changes nothing.
    std::fs::write(&config, "[sensing]\ndropout_probability = 0.5\n").unwrap();
    let output = replay(&[out.to_str().unwrap(), "--controller", "--config", config.to_str().unwrap(), "--json"]);
    assert_eq!(json_of(&output)["bit_exact"], true);
}

#[test]
fn open_loop_replay_reproduces_a_rapier_episode_bit_exactly() {
    let out = fresh_dir("replay-open-loop");
    // The repository's own object files, beside this crate.
    let objects = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().join("shared").join("objects");
    let heavy = objects.join("cylinder-heavy.toml");
    let args = ["--object", heavy.to_str().unwrap(), "--motion", "figure-eight", "--pos-noise", "0.002"];
    let recorded = summary_of(&inhand_run(&args, &out));
    let output = replay(&[out.to_str().unwrap(), "--open-loop", "--json"]);
    let result = json_of(&output);
    assert_eq!(result["bit_exact"], true, "{result}");
    assert_eq!(result["cycles"].as_u64(), Some(recorded.outcome.cycles + 1));
    assert_eq!(result["max_position_difference_m"].as_f64(), Some(0.0));
    assert_eq!(result["success"].as_bool(), Some(recorded.outcome.success));
    // The replay is a run of its own: its summary reports the recorded outcome, and its options
    // are the recorded episode's, its controller playing the log.
    let again = inhand_tests::read_summary(&out.join("replay-open-loop"));
    assert_eq!(again.outcome, recorded.outcome);
    assert_eq!((again.options.episode.seed, again.options.sim), (recorded.options.episode.seed, recorded.options.sim));
    assert!(again.options.play_commands.is_some_and(|log| log.ends_with("episode.log")));
}

#[test]
fn replaying_what_is_not_a_log_is_a_clear_error() {
    let out = fresh_dir("replay-bad");
    std::fs::write(out.join("episode.log"), b"not a log").unwrap();
    for mode in ["--controller", "--open-loop"] {
        let output = replay(&[out.to_str().unwrap(), mode]);
        assert_eq!(output.status.code(), Some(2), "{mode}");
        let stderr = String::from_utf8(output.stderr).unwrap();
        assert!(stderr.contains("is not an inhand episode log") && stderr.lines().count() == 1, "{stderr}");
    }
    let output = replay(&[out.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2), "a mode is required");
}

#[test]
fn episodes_with_injected_faults_replay_bit_exactly() {
    // The log names the faults; the replay injects the same (a NaN command after the guard) and
    // answers corrupt states by holding, as the controller process did.
    for fault in ["nan-command", "nan-state"] {
        let out = fresh_dir("replay-fault");
        let config = inhand_tests::short_config();
        let args = ["--config", config.to_str().unwrap(), "--inject-fault", fault, "--inject-every", "50"];
        inhand_run(&args, &out);
        let result = inhand_studies::replay::controller(&out, None, &out.join("replay.svg")).unwrap();
        assert!(result.bit_exact, "{fault}: {result:?}");
        assert_eq!(result.commands as u64, inhand_tests::SHORT_CYCLES, "{fault}");
    }
}
