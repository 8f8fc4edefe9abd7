//! Wall time of one default 3 s episode (cylinder, translate-y): as four processes in lockstep
//! over iceoryx2 (`inhand run`), and as four threads on iceoryx2's `local` service, side by
//! side in one run. Needs the release binaries: `cargo build --release --workspace --bins`.

use criterion::{Criterion, criterion_group, criterion_main};
use inhand_runtime::{EpisodeArgs, RunOptions};
use std::path::PathBuf;
use std::process::Command;
use std::time::Duration;

fn release_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("bench executable");
    let dir = exe.parent().and_then(|d| d.parent()).expect("target/release").to_path_buf();
    assert!(dir.join("inhand-sim-rapier").is_file(), "build first: cargo build --release --workspace --bins");
    dir
}

fn episode(c: &mut Criterion) {
    let dir = release_dir();
    let out = std::env::temp_dir().join(format!("inhand-bench-{}", std::process::id()));
    let mut group = c.benchmark_group("episode_3s");
    group.sample_size(10).measurement_time(Duration::from_secs(30)).warm_up_time(Duration::from_secs(2));
    group.bench_function("processes_ipc", |b| {
        b.iter(|| {
            let status =
                Command::new(dir.join("inhand")).args(["run", "--out"]).arg(&out).output().expect("inhand runs");
            assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
        })
    });
    let mut k = 0;
    group.bench_function("threads_local", |b| {
        b.iter(|| {
            k += 1;
            let id = format!("bench{}x{k}", std::process::id());
            let run = RunOptions::lockstep(EpisodeArgs::default(), id, out.clone()).resolve().expect("default episode");
            inhand_launcher::local_run::run_local(&run).expect("local episode");
        })
    });
    group.finish();
    let _ = std::fs::remove_dir_all(out);
}

criterion_group!(benches, episode);
criterion_main!(benches);
