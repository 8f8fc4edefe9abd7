//! `inhand bench episode`: the default episode (cylinder, translate-y, 3 s, lockstep) as
//! `inhand run` runs it, `--runs` times under each placement, interleaved so that each
//! placement sees the same machine. Per placement: the median wall time (and its spread), and
//! the figures that do not depend on how busy the machine is — context switches and CPU time
//! of all four processes per cycle, from the kernel's accounting of each process (wait4), and
//! each process's peak resident memory. Beside them: the run's shared memory at its peak
//! (`/dev/shm`, sampled every few milliseconds), and with `--syscalls` the system calls per
//! cycle of one more episode under `strace -f -c`.

use inhand_launcher::bad_input::BadInput;
use inhand_launcher::launcher::{LaunchError, ProcessUsage, RunUsage, launch};
use inhand_runtime::run::fresh_run_id;
use inhand_runtime::{EpisodeArgs, Placement, RunOptions};
use inhand_studies::sweep::stats::median;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// One placement's figures.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PlacementFigures {
    pub placement: Placement,
    pub runs: usize,
    /// `inhand run`'s wall time (the launcher's: spawn to the last exit), seconds.
    pub wall_s_median: f64,
    pub wall_s_min: f64,
    pub wall_s_max: f64,
    pub cycles: u64,
    /// All four processes, medians over the runs.
    pub context_switches_per_cycle: f64,
    pub voluntary_switches_per_cycle: f64,
    pub cpu_us_per_cycle: f64,
    pub user_us_per_cycle: f64,
    pub system_us_per_cycle: f64,
    /// Each process's peak resident memory, the largest over the runs.
    pub max_rss_mb: Vec<(String, f64)>,
    /// The run's files in /dev/shm at their largest: allocated and apparent size.
    pub shm_peak_kb: f64,
    pub shm_apparent_peak_kb: f64,
}

/// `bench-episode.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EpisodeBench {
    pub placements: Vec<PlacementFigures>,
    /// System calls per cycle under `strace -f -c` (one episode, default placement), and the
    /// commonest calls with their counts per cycle.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub syscalls_per_cycle: Option<f64>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub syscalls: Vec<(String, f64)>,
}

/// The allocated and apparent bytes of this user's inhand files in /dev/shm now.
fn shm_bytes() -> (u64, u64) {
    use std::os::unix::fs::MetadataExt;
    let prefix =
        inhand_runtime::transport::PREFIX_PATTERN.replace("{uid}", &inhand_runtime::transport::uid().to_string());
    let mut total = (0, 0);
    if let Ok(entries) = std::fs::read_dir("/dev/shm") {
        for entry in entries.flatten() {
            if entry.file_name().to_string_lossy().starts_with(&prefix)
                && let Ok(meta) = entry.metadata()
            {
                total.0 += meta.blocks() * 512;
                total.1 += meta.size();
            }
        }
    }
    total
}

/// One measured episode: what its processes used, its cycles, and its shared memory at the
/// peak (allocated, apparent bytes).
#[derive(Debug, Clone)]
struct Measured {
    usage: RunUsage,
    cycles: u64,
    shm: (u64, u64),
}

/// Runs `options` while sampling /dev/shm.
fn one(options: &RunOptions) -> Result<Measured, LaunchError> {
    let stop = AtomicBool::new(false);
    let (baseline_allocated, baseline_apparent) = shm_bytes();
    let (summary, peak) = std::thread::scope(|scope| {
        let sampler = scope.spawn(|| {
            let mut peak = (0, 0);
            while !stop.load(Ordering::Relaxed) {
                let (a, b) = shm_bytes();
                peak =
                    (peak.0.max(a.saturating_sub(baseline_allocated)), peak.1.max(b.saturating_sub(baseline_apparent)));
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
            peak
        });
        let summary = launch(options);
        stop.store(true, Ordering::Relaxed);
        (summary, sampler.join().unwrap_or_default())
    });
    let summary = summary?;
    let usage = RunUsage::read(&options.out_dir())
        .ok_or_else(|| LaunchError::Summary(format!("{}: no processes.json", options.out_dir().display())))?;
    Ok(Measured { usage, cycles: summary.outcome.cycles, shm: peak })
}

fn figures(placement: Placement, runs: &[Measured]) -> PlacementFigures {
    let per_cycle = |f: &dyn Fn(&ProcessUsage) -> f64| -> f64 {
        let values = runs.iter().map(|m| m.usage.processes.iter().map(f).sum::<f64>() / m.cycles as f64).collect();
        median(values).unwrap_or(f64::NAN)
    };
    let walls: Vec<f64> = runs.iter().map(|m| m.usage.wall_s).collect();
    let mut rss: Vec<(String, f64)> = Vec::new();
    for m in runs {
        for p in &m.usage.processes {
            match rss.iter_mut().find(|(name, _)| *name == p.process) {
                Some((_, mb)) => *mb = mb.max(p.max_rss_mb),
                None => rss.push((p.process.clone(), p.max_rss_mb)),
            }
        }
    }
    rss.sort_by(|a, b| a.0.cmp(&b.0));
    PlacementFigures {
        placement,
        runs: runs.len(),
        // f64::min and max skip the NaN start: NaN only for no runs.
        wall_s_min: walls.iter().copied().fold(f64::NAN, f64::min),
        wall_s_max: walls.iter().copied().fold(f64::NAN, f64::max),
        wall_s_median: median(walls).unwrap_or(f64::NAN),
        cycles: runs.first().map_or(0, |m| m.cycles),
        context_switches_per_cycle: per_cycle(&|p| (p.voluntary_switches + p.involuntary_switches) as f64),
        voluntary_switches_per_cycle: per_cycle(&|p| p.voluntary_switches as f64),
        cpu_us_per_cycle: per_cycle(&|p| (p.user_s + p.system_s) * 1e6),
        user_us_per_cycle: per_cycle(&|p| p.user_s * 1e6),
        system_us_per_cycle: per_cycle(&|p| p.system_s * 1e6),
        max_rss_mb: rss,
        shm_peak_kb: runs.iter().map(|m| m.shm.0).max().unwrap_or(0) as f64 / 1024.0,
        shm_apparent_peak_kb: runs.iter().map(|m| m.shm.1).max().unwrap_or(0) as f64 / 1024.0,
    }
}

/// One default episode under `strace -f -c`: (calls per cycle, the commonest per cycle).
fn syscalls(out: &Path) -> Result<(f64, Vec<(String, f64)>), LaunchError> {
    let fail = |e: String| LaunchError::BadInput(BadInput::input("--syscalls", e));
    let exe = std::env::current_exe().map_err(|e| fail(e.to_string()))?;
    let dir = out.join("strace-run");
    let table = out.join("strace.txt");
    let status = std::process::Command::new("strace")
        .args(["-f", "-c", "-o"])
        .arg(&table)
        .arg(&exe)
        .args(["run", "--out"])
        .arg(&dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .map_err(|e| fail(format!("cannot run strace ({e}); install it (Debian: apt install strace)")))?;
    if !status.success() {
        return Err(fail(format!("the episode under strace failed ({status})")));
    }
    let cycles =
        inhand_recorder::Summary::read(&dir.join("summary.json")).map_err(|e| fail(e.to_string()))?.outcome.cycles;
    let text = std::fs::read_to_string(&table).map_err(|e| fail(e.to_string()))?;
    // Rows: % time, seconds, usecs/call, calls, [errors], syscall; the last row is the total.
    let mut rows: Vec<(String, f64)> = Vec::new();
    let mut total = None;
    for line in text.lines() {
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.len() < 5 || fields[0].starts_with('%') || fields[0].starts_with('-') {
            continue;
        }
        let (Some(name), Ok(calls)) = (fields.last(), fields[3].parse::<f64>()) else { continue };
        if *name == "total" {
            total = Some(calls);
        } else {
            rows.push((name.to_string(), calls / cycles as f64));
        }
    }
    rows.sort_by(|a, b| b.1.total_cmp(&a.1));
    rows.truncate(8);
    let total = total.ok_or_else(|| fail(format!("no total in {}", table.display())))?;
    Ok((total / cycles as f64, rows))
}

/// Runs the benchmark; writes `bench-episode.json` into `out`.
pub fn run(
    runs: usize,
    placements: &[Placement],
    with_syscalls: bool,
    out: &Path,
) -> Result<EpisodeBench, LaunchError> {
    std::fs::create_dir_all(out)
        .map_err(|e| LaunchError::BadInput(BadInput::input(format!("{}", out.display()), e)))?;
    let mut results: Vec<Vec<Measured>> = vec![Vec::new(); placements.len()];
    for k in 0..runs {
        for (p, &placement) in placements.iter().enumerate() {
            let dir: PathBuf = out.join(format!("{}-{k:02}", placement.name()));
            let options = RunOptions {
                placement: Some(placement),
                ..RunOptions::lockstep(EpisodeArgs::default(), fresh_run_id(), dir.clone())
            };
            results[p].push(one(&options)?);
            let _ = std::fs::remove_file(dir.join("episode.log"));
        }
    }
    let (syscalls_per_cycle, syscalls) = if with_syscalls {
        let (total, rows) = syscalls(out)?;
        (Some(total), rows)
    } else {
        (None, Vec::new())
    };
    let report = EpisodeBench {
        placements: placements.iter().zip(&results).map(|(&p, r)| figures(p, r)).collect(),
        syscalls_per_cycle,
        syscalls,
    };
    let json = out.join("bench-episode.json");
    std::fs::write(&json, serde_json::to_string_pretty(&report).expect("plain data") + "\n")
        .map_err(|e| LaunchError::Summary(format!("{}: {e}", json.display())))?;
    Ok(report)
}

/// The table `inhand bench episode` prints.
pub fn table(report: &EpisodeBench) -> String {
    let mut lines = vec![format!(
        "{:<10} {:>5} {:>9} {:>17} {:>11} {:>9} {:>9}  peak RSS (MB)",
        "placement", "runs", "wall p50", "wall min … max", "switches/c", "CPU µs/c", "shm kB"
    )];
    for p in &report.placements {
        let rss: Vec<String> = p.max_rss_mb.iter().map(|(name, mb)| format!("{name} {mb:.1}")).collect();
        lines.push(format!(
            "{:<10} {:>5} {:>8.3}s {:>7.3} … {:>6.3}s {:>11.2} {:>9.1} {:>9.0}  {}",
            p.placement.name(),
            p.runs,
            p.wall_s_median,
            p.wall_s_min,
            p.wall_s_max,
            p.context_switches_per_cycle,
            p.cpu_us_per_cycle,
            p.shm_peak_kb,
            rss.join(", ")
        ));
    }
    if let Some(total) = report.syscalls_per_cycle {
        let top: Vec<String> = report.syscalls.iter().map(|(name, n)| format!("{name} {n:.2}")).collect();
        lines.push(format!("system calls per cycle (strace -f -c, one episode): {total:.2}: {}", top.join(", ")));
    }
    lines.join("\n")
}
