//! `inhand bench latency`, `inhand run --realtime` and `--spin` on real processes: the bench's
//! figures have the promised shape and come from every cycle; real-time stepping keeps wall
//! time with simulated time and reports its counts; busy-polling changes nothing but speed
//! (lockstep is deterministic whatever the waiting). Timings themselves are benchmark figures,
//! never asserted here.

use inhand_tests::{SHORT_CYCLES, binary, comparable, fresh_dir, inhand_run, json_of, short_config, summary_of};
use std::process::Command;
use std::sync::Mutex;

/// One at a time: four spinning processes would starve a real-time run beside them.
static ALONE: Mutex<()> = Mutex::new(());

fn percentiles_are_ordered(p: &serde_json::Value, n: u64, what: &str) {
    let get = |k: &str| p[k].as_f64().unwrap_or_else(|| panic!("{what}.{k} in {p}"));
    assert!(get("p50_us") > 0.0, "{what}: {p}");
    assert!(
        get("p50_us") <= get("p90_us") && get("p90_us") <= get("p99_us") && get("p99_us") <= get("max_us"),
        "{what}: {p}"
    );
    assert_eq!(p["n"].as_u64().unwrap(), n, "{what}");
}

#[test]
fn the_latency_bench_measures_every_hop_of_every_cycle_and_both_baselines() {
    let _alone = ALONE.lock().unwrap_or_else(|e| e.into_inner());
    let out = fresh_dir("latency");
    let output = Command::new(binary("inhand"))
        .args(["bench", "latency", "--cycles", "2500", "--json", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let report = json_of(&output);
    // 2500 answered cycles (then the last state), the first 10 left out.
    let cycles = 2500 - 10;
    for hop in ["sim_to_noise", "noise_to_controller", "controller_to_sim"] {
        percentiles_are_ordered(&report["hops"][hop], cycles, hop);
    }
    for key in ["cycle", "sim_step", "controller_step"] {
        percentiles_are_ordered(&report[key], cycles, key);
    }
    for key in ["baseline_iceoryx2_rtt", "baseline_uds_rtt"] {
        percentiles_are_ordered(&report[key], 2500, key);
    }
    // A cycle contains its three hops and both steps.
    let p50 = |v: &serde_json::Value| v["p50_us"].as_f64().unwrap();
    assert!(p50(&report["cycle"]) > p50(&report["sim_step"]));
    assert!(report["hop_ratio_p50"].as_f64().unwrap() > 0.0);
    assert!(std::fs::read_to_string(out.join("latency.svg")).unwrap().starts_with("<svg"));
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("latency.json")).unwrap()).unwrap();
    assert_eq!(written, report);
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn a_real_time_episode_keeps_wall_time_with_simulated_time_and_reports_its_counts() {
    let _alone = ALONE.lock().unwrap_or_else(|e| e.into_inner());
    let out = fresh_dir("realtime");
    let config = short_config();
    let short = ["--config", config.to_str().unwrap()];
    let summary = summary_of(&inhand_run(&[&short[..], &["--realtime"]].concat(), &out));
    assert!(summary.outcome.success, "{summary:?}");
    let realtime = summary.realtime.as_ref().expect("a real-time run reports its counts");
    assert_eq!(realtime.rate_hz, 1000.0);
    let steps = realtime.steps;
    // Every step of the 1.1 s episode and its last state, recorded or (a starved recorder) lost.
    assert_eq!(steps + realtime.lost_cycles, SHORT_CYCLES + 1, "{realtime:?}");
    for (count, n) in [
        ("deadline_misses", realtime.deadline_misses),
        ("late_commands", realtime.late_commands),
        ("stale_steps", realtime.stale_steps),
    ] {
        assert!(n <= steps, "{count}: {realtime:?}");
    }
    assert!(realtime.jitter_p50_us <= realtime.jitter_p99_us && realtime.jitter_p99_us <= realtime.jitter_max_us);
    // Stepping at 1 kHz the episode cannot take less wall time than it simulates.
    assert!(summary.wall_s >= SHORT_CYCLES as f64 / 1000.0, "{summary:?}");
    // A lockstep run reports no real-time block.
    let lockstep = summary_of(&inhand_run(&short, &out));
    assert!(lockstep.realtime.is_none(), "{lockstep:?}");
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn busy_polling_gives_the_very_same_episode_as_blocking() {
    let _alone = ALONE.lock().unwrap_or_else(|e| e.into_inner());
    // A short episode: four spinning processes share two cores.
    let dir = fresh_dir("spin");
    let config = short_config();
    let args = ["--config", config.to_str().unwrap()];
    let blocking = comparable(summary_of(&inhand_run(&args, &dir.join("blocking"))));
    let spinning = comparable(summary_of(&inhand_run(&[&args[..], &["--spin"]].concat(), &dir.join("spinning"))));
    assert_eq!(blocking, spinning);
    std::fs::remove_dir_all(&dir).ok();
}
