//! `--shard K/N` and `inhand merge`: a sweep run as three parts and merged gives the JSON and
//! the figures of the same sweep run whole; an incomplete or doubled set of parts is refused,
//! naming what is wrong; the Ray driver (`scripts/ray_shards.py`, on a local Ray instance)
//! runs each part as a Ray task and merges them into the same sweep.

use inhand_tests::{binary, fresh_dir, json_of, short_config};
use std::path::Path;
use std::process::{Command, Output};

fn sweep(out: &Path, extra: &[&str]) -> Output {
    Command::new(binary("inhand"))
        .args(["sweep", "--exp", "exp1", "--runs", "1", "--jobs", "2", "--seed", "3", "--config"])
        .arg(short_config())
        .args(extra)
        .arg("--out")
        .arg(out)
        .args(["--json"])
        .output()
        .expect("inhand runs")
}

fn merge(dirs: &[&Path], out: &Path) -> Output {
    Command::new(binary("inhand")).arg("merge").args(dirs).arg("--out").arg(out).arg("--json").output().unwrap()
}

/// The value without its wall times (the one figure a part cannot share with the whole).
fn without_wall_times(mut value: serde_json::Value) -> serde_json::Value {
    match &mut value {
        serde_json::Value::Object(map) => {
            map.remove("wall_s");
            for v in map.values_mut() {
                *v = without_wall_times(v.take());
            }
        }
        serde_json::Value::Array(items) => {
            for v in items.iter_mut() {
                *v = without_wall_times(v.take());
            }
        }
        _ => {}
    }
    value
}

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn three_merged_parts_of_a_sweep_are_the_whole_sweep() {
    let root = fresh_dir("shard");
    let whole = root.join("whole");
    let whole_json = json_of(&sweep(&whole, &[]));

    let parts: Vec<_> = (1..=3).map(|k| root.join(format!("part-{k}"))).collect();
    let mut episodes = 0;
    for (k, part) in parts.iter().enumerate() {
        let output = sweep(part, &["--shard", &format!("{}/3", k + 1)]);
        assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
        let shard = read_json(&part.join("shard.json"));
        assert_eq!(shard["n"], 3);
        // Interleaved: part k holds episodes k-1, k-1+3, …, with the whole sweep's seeds.
        for (i, entry) in shard["results"].as_array().unwrap().iter().enumerate() {
            let index = entry[0].as_u64().unwrap();
            assert_eq!(index, (k + 3 * i) as u64);
            assert_eq!(entry[1]["finished"]["seed"], 3 + index, "{entry}");
        }
        episodes += shard["results"].as_array().unwrap().len();
        assert!(!part.join("sweep.json").exists(), "a part writes no report of its own");
    }
    assert_eq!(episodes, 10);

    let merged = root.join("merged");
    // The parts in any order.
    let merged_json = json_of(&merge(&[&parts[2], &parts[0], &parts[1]], &merged));
    assert_eq!(without_wall_times(merged_json), without_wall_times(whole_json));
    assert_eq!(
        without_wall_times(read_json(&merged.join("sweep.json"))),
        without_wall_times(read_json(&whole.join("sweep.json")))
    );
    for figure in std::fs::read_dir(&whole).unwrap().map(|e| e.unwrap().path()) {
        if figure.extension().is_some_and(|e| e == "svg") {
            let name = figure.file_name().unwrap();
            assert_eq!(std::fs::read(&figure).unwrap(), std::fs::read(merged.join(name)).unwrap(), "{name:?}");
        }
    }

    // Two parts of three, or one part twice: a one-line error naming it, exit status 2.
    let refused = merge(&[&parts[0], &parts[2]], &root.join("refused"));
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("parts 2/3 of 3 are missing"), "{refused:?}");
    let twice = merge(&[&parts[0], &parts[1], &parts[1]], &root.join("twice"));
    assert_eq!(twice.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&twice.stderr).contains("part 2/3 is there twice"), "{twice:?}");
}

#[test]
fn the_ray_driver_runs_the_parts_as_ray_tasks_and_merges_them_into_the_whole_sweep() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let python = repo.join("scripts/.venv/bin/python");
    if !inhand_tests::python_env(&python, "bash scripts/setup-ray.sh") {
        return;
    }
    let root = fresh_dir("ray");
    let whole = root.join("whole");
    let whole_json = json_of(&sweep(&whole, &[]));
    let out = root.join("ray");
    let driver = Command::new(&python)
        .arg(repo.join("scripts/ray_shards.py"))
        .args(["--shards", "3", "--out"])
        .arg(&out)
        .args(["--", "sweep", "--exp", "exp1", "--runs", "1", "--seed", "3", "--config"])
        .arg(short_config())
        .env("INHAND", binary("inhand"))
        // A local Ray instance of this test's own, not a cluster the machine may know of.
        .env_remove("RAY_ADDRESS")
        .output()
        .unwrap();
    assert!(driver.status.success(), "{}", String::from_utf8_lossy(&driver.stderr));
    for k in 1..=3 {
        let shard = read_json(&out.join(format!("shard-{k}-of-3")).join("shard.json"));
        assert_eq!((shard["k"].as_u64(), shard["n"].as_u64()), (Some(k), Some(3)));
    }
    assert_eq!(without_wall_times(read_json(&out.join("sweep.json"))), without_wall_times(whole_json));
}
