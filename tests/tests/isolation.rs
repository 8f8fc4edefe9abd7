//! Runs are isolated: episodes started at the same time, each under its own run id, give the
//! very summaries they give one at a time.

use inhand_tests::{fresh_dir, inhand_run, summary_of, without_wall_time};

fn episode_args(k: usize) -> Vec<String> {
    let object = ["cylinder", "sphere", "box", "cylinder"][k];
    let motion = ["translate-y", "rotate-y", "translate-y", "rotate-y"][k];
    ["--object", object, "--motion", motion, "--pos-noise", "0.003", "--force-noise", "0.2", "--seed"]
        .iter()
        .map(|s| s.to_string())
        .chain([(10 + k).to_string()])
        .collect()
}

fn run(k: usize) -> serde_json::Value {
    let out = fresh_dir(&format!("iso{k}"));
    let args = episode_args(k);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let summary = without_wall_time(summary_of(&inhand_run(&args, &out)));
    std::fs::remove_dir_all(out).unwrap();
    summary
}

#[test]
fn parallel_runs_give_the_summaries_of_sequential_ones() {
    let parallel: Vec<serde_json::Value> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..4).map(|k| s.spawn(move || run(k))).collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (k, summary) in parallel.iter().enumerate() {
        assert_eq!(summary, &run(k), "episode {k} differs when run beside others");
    }
}
