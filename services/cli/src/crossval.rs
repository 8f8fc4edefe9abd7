//! `inhand crossval`: the same episodes on rapier and on PyBullet, compared, so that a result
//! that holds in only one physics engine shows up. Each episode is a full `inhand run` of each
//! engine with the same scenario, seed and controller; their object trajectories, contact
//! forces and loop rates are compared from the two episode logs.

use crate::batch::{EpisodeResult, run_all};
use crate::launcher::{LaunchError, batch_run};
use crate::settings::Settings;
use inhand_recorder::Summary;
use inhand_recorder::{LogRecord, read_log};
use inhand_recorder::{Trajectory, overlay_svg};
use inhand_shared::Engine as Simulator;
use inhand_shared::RunOptions;
use inhand_shared::frames::{FINGERS, Phase};
use inhand_shared::task::Task;
use plotters::style::{BLUE, GREEN, RED};
use serde::Serialize;
use std::path::{Path, PathBuf};

pub const DEFAULT_OBJECTS: [&str; 3] = ["sphere", "cylinder", "box"];
pub const DEFAULT_MOTIONS: [&str; 2] = ["translate-y", "rotate-y"];

#[derive(Debug, Clone)]
pub struct CrossvalPlan {
    pub out: PathBuf,
    pub objects: Vec<String>,
    pub motions: Vec<String>,
    pub seed: u64,
    pub settings: Settings,
    /// Episodes at once; 1 (the default) keeps the loop rates comparable.
    pub jobs: usize,
}

/// Contact forces of one engine over the manipulate phase.
#[derive(Debug, Clone, Serialize)]
pub struct ForceStats {
    /// Mean of the four fingertips' summed force.
    pub mean_total_n: f64,
    /// Its standard deviation over the steps (how much the grip chatters).
    pub std_total_n: f64,
    /// Each fingertip's mean force: thumb, first, middle, ring.
    pub mean_per_finger_n: [f64; FINGERS],
}

#[derive(Debug, Clone, Serialize)]
pub struct EngineForces {
    pub rapier: ForceStats,
    pub pybullet: ForceStats,
    /// PyBullet's mean total force over rapier's.
    pub mean_total_ratio: f64,
}

/// One figure of each engine.
#[derive(Debug, Clone, Serialize)]
pub struct PerEngine {
    pub rapier: f64,
    pub pybullet: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct CrossvalEpisode {
    pub object: String,
    pub motion: String,
    pub rapier: Option<Summary>,
    pub pybullet: Option<Summary>,
    /// Largest difference between the engines' object trajectories over the manipulate phase,
    /// over the motion's scale (metres for translations, radians for rotations).
    pub trajectory_diff_max_ratio: Option<f64>,
    pub trajectory_diff_rms_ratio: Option<f64>,
    pub force_stats: Option<EngineForces>,
    /// Control cycles per second of wall time, from the first to the last state's send stamp.
    pub cycles_per_s: Option<PerEngine>,
    /// Median time from a command's arrival at the simulator to its next state's send: the
    /// engine's step with its sensing and publishing, in microseconds.
    pub sim_step_p50_us: Option<PerEngine>,
    /// What the launcher saw of an engine's run that failed as a run.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct CrossvalReport {
    pub episodes: Vec<CrossvalEpisode>,
    pub both_successful: usize,
    pub wall_s: f64,
}

/// `OBJECT-MOTION`, with an object file's stem: names the runs' directories and the plots.
pub fn episode_name(object: &str, motion: &str) -> String {
    let stem = Path::new(object).file_stem().map_or_else(|| object.to_string(), |s| s.to_string_lossy().into_owned());
    format!("{stem}-{motion}")
}

fn launch_of(plan: &CrossvalPlan, object: &str, motion: &str, sim: Simulator) -> RunOptions {
    let episode = plan.settings.episode(object, motion, (0.0, 0.0), plan.seed);
    let out = plan.out.join(format!("{}-{}", episode_name(object, motion), sim.name()));
    RunOptions { sim, ..batch_run(episode, out, inhand_shared::run::fresh_run_id()) }
}

/// Runs every (object, motion) on both engines; writes DIR/crossval.json and one overlaid
/// trajectory plot per episode.
pub fn run(plan: &CrossvalPlan) -> Result<CrossvalReport, LaunchError> {
    let started = std::time::Instant::now();
    let pairs: Vec<(String, String)> =
        plan.objects.iter().flat_map(|o| plan.motions.iter().map(move |m| (o.clone(), m.clone()))).collect();
    let launches: Vec<RunOptions> = pairs
        .iter()
        .flat_map(|(o, m)| [Simulator::Rapier, Simulator::Pybullet].map(|sim| launch_of(plan, o, m, sim)))
        .collect();
    let results = run_all(&launches, plan.jobs, "crossval")?;
    let mut episodes = Vec::new();
    for (k, (object, motion)) in pairs.iter().enumerate() {
        let (rapier, pybullet) = (&results[2 * k], &results[2 * k + 1]);
        let (rapier_out, pybullet_out) = (&launches[2 * k].out_dir(), &launches[2 * k + 1].out_dir());
        let task = Task::from_name(motion).ok_or_else(|| LaunchError::BadInput(format!("--motion {motion}")))?;
        let mut episode = CrossvalEpisode {
            object: object.clone(),
            motion: motion.clone(),
            rapier: rapier.summary().cloned(),
            pybullet: pybullet.summary().cloned(),
            trajectory_diff_max_ratio: None,
            trajectory_diff_rms_ratio: None,
            force_stats: None,
            cycles_per_s: None,
            sim_step_p50_us: None,
            errors: [rapier, pybullet]
                .iter()
                .filter_map(|r| match r {
                    EpisodeResult::Failed { message, .. } => Some(message.clone()),
                    EpisodeResult::Finished(_) => None,
                })
                .collect(),
        };
        if let (Ok(a), Ok(b)) = (read_log(&rapier_out.join("episode.log")), read_log(&pybullet_out.join("episode.log")))
        {
            let (max, rms) = trajectory_difference(&a.records, &b.records, task);
            episode.trajectory_diff_max_ratio = max;
            episode.trajectory_diff_rms_ratio = rms;
            let (fa, fb) = (force_stats(&a.records), force_stats(&b.records));
            episode.force_stats =
                Some(EngineForces { mean_total_ratio: fb.mean_total_n / fa.mean_total_n, rapier: fa, pybullet: fb });
            episode.cycles_per_s = Some(PerEngine { rapier: loop_rate(&a.records), pybullet: loop_rate(&b.records) });
            episode.sim_step_p50_us =
                Some(PerEngine { rapier: sim_step_p50_us(&a.records), pybullet: sim_step_p50_us(&b.records) });
            let plot = plan.out.join(format!("{}.svg", episode_name(object, motion)));
            if let Err(e) = plot_pair(&plot, object, task, &a.records, &b.records) {
                tracing::warn!("crossval plot of {object} {motion}: {e}");
            }
        }
        episodes.push(episode);
    }
    let both_successful = episodes
        .iter()
        .filter(|e| {
            e.rapier.as_ref().is_some_and(|s| s.outcome.success)
                && e.pybullet.as_ref().is_some_and(|s| s.outcome.success)
        })
        .count();
    let report = CrossvalReport { episodes, both_successful, wall_s: started.elapsed().as_secs_f64() };
    let json = serde_json::to_string_pretty(&report).expect("report serialises");
    std::fs::write(plan.out.join("crossval.json"), json)
        .map_err(|e| LaunchError::Summary(format!("{}: {e}", plan.out.join("crossval.json").display())))?;
    Ok(report)
}

fn manipulating(records: &[LogRecord]) -> impl Iterator<Item = &LogRecord> {
    records.iter().filter(|r| r.truth.header.phase() == Some(Phase::Manipulate))
}

/// Max and rms, over the manipulate phase's common steps, of the distance between the two
/// engines' object poses (position for translations, angle for rotations) over the task's scale.
fn trajectory_difference(a: &[LogRecord], b: &[LogRecord], task: Task) -> (Option<f64>, Option<f64>) {
    let diffs: Vec<f64> = manipulating(a)
        .zip(manipulating(b))
        .map(|(x, y)| {
            let (p, q) = (x.truth.object_pose_world.to_isometry(), y.truth.object_pose_world.to_isometry());
            let d = if task.is_rotation() {
                p.rotation.angle_to(&q.rotation)
            } else {
                (p.translation.vector - q.translation.vector).norm()
            };
            d / task.scale()
        })
        .collect();
    if diffs.is_empty() {
        return (None, None);
    }
    let max = diffs.iter().copied().fold(0.0, f64::max);
    let rms = (diffs.iter().map(|d| d * d).sum::<f64>() / diffs.len() as f64).sqrt();
    (Some(max), Some(rms))
}

fn force_stats(records: &[LogRecord]) -> ForceStats {
    let mut totals = Vec::new();
    let mut per_finger = [0.0; FINGERS];
    for r in manipulating(records) {
        let forces = r.state.fingertips.map(|t| t.force_n);
        totals.push(forces.iter().sum::<f64>());
        for f in 0..FINGERS {
            per_finger[f] += forces[f];
        }
    }
    let n = totals.len().max(1) as f64;
    let mean = totals.iter().sum::<f64>() / n;
    let var = totals.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / n;
    ForceStats { mean_total_n: mean, std_total_n: var.sqrt(), mean_per_finger_n: per_finger.map(|s| s / n) }
}

fn loop_rate(records: &[LogRecord]) -> f64 {
    match (records.first(), records.last()) {
        (Some(first), Some(last)) if last.state.header.send_time_ns > first.state.header.send_time_ns => {
            let seconds = (last.state.header.send_time_ns - first.state.header.send_time_ns) as f64 * 1e-9;
            (last.state.header.seq - first.state.header.seq) as f64 / seconds
        }
        _ => f64::NAN,
    }
}

fn sim_step_p50_us(records: &[LogRecord]) -> f64 {
    // A state's receive stamp is when the command of the cycle before reached the simulator.
    let mut steps: Vec<u64> = records
        .iter()
        .map(|r| r.state.header)
        .filter(|h| h.recv_time_ns > 0 && h.send_time_ns > h.recv_time_ns)
        .map(|h| h.send_time_ns - h.recv_time_ns)
        .collect();
    inhand_recorder::Percentiles::of_ns(&mut steps).p50_us
}

fn plot_pair(path: &Path, object: &str, task: Task, a: &[LogRecord], b: &[LogRecord]) -> Result<(), String> {
    let trajectory = |records: &[LogRecord]| {
        let mut t = Trajectory::default();
        for r in records {
            if let Some(command) = &r.command {
                t.add(&r.truth, command);
            }
        }
        t.lines(task)
    };
    let (ra, pb) = (trajectory(a), trajectory(b));
    let series = [
        ("rapier".to_string(), ra.achieved, BLUE),
        ("pybullet".to_string(), pb.achieved, GREEN),
        ("reference".to_string(), ra.reference, RED),
    ];
    overlay_svg(path, &format!("{object} {}: rapier vs PyBullet", task.name()), ra.x_label, ra.y_label, &series)
}

/// The table `inhand crossval` prints.
pub fn table(report: &CrossvalReport) -> String {
    let mut out = format!(
        "{:<10} {:<12} {:>8} {:>8} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8} {:>8} {:>8} {:>7} {:>7}\n",
        "object",
        "motion",
        "rapier",
        "pybullet",
        "max err r",
        "max err p",
        "diff max",
        "diff rms",
        "force r",
        "force p",
        "cyc/s r",
        "cyc/s p",
        "step r",
        "step p"
    );
    let opt = |v: Option<f64>, d: usize| v.map_or_else(|| "-".to_string(), |v| format!("{v:.d$}"));
    for e in &report.episodes {
        let outcome = |s: &Option<Summary>| {
            s.as_ref().map_or("failed".to_string(), |s| {
                if s.outcome.success {
                    "ok".into()
                } else {
                    s.outcome.failure.map_or("inexact".into(), |f| {
                        serde_json::to_value(f).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default()
                    })
                }
            })
        };
        let max_err = |s: &Option<Summary>| s.as_ref().map(|s| s.outcome.max_tracking_error_ratio);
        out += &format!(
            "{:<10} {:<12} {:>8} {:>8} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8} {:>8} {:>8} {:>7} {:>7}\n",
            e.object,
            e.motion,
            outcome(&e.rapier),
            outcome(&e.pybullet),
            opt(max_err(&e.rapier), 3),
            opt(max_err(&e.pybullet), 3),
            opt(e.trajectory_diff_max_ratio, 3),
            opt(e.trajectory_diff_rms_ratio, 3),
            opt(e.force_stats.as_ref().map(|f| f.rapier.mean_total_n), 2),
            opt(e.force_stats.as_ref().map(|f| f.pybullet.mean_total_n), 2),
            opt(e.cycles_per_s.as_ref().map(|c| c.rapier), 0),
            opt(e.cycles_per_s.as_ref().map(|c| c.pybullet), 0),
            opt(e.sim_step_p50_us.as_ref().map(|c| c.rapier), 0),
            opt(e.sim_step_p50_us.as_ref().map(|c| c.pybullet), 0),
        );
    }
    out += &format!(
        "both engines successful: {}/{} in {:.1} s",
        report.both_successful,
        report.episodes.len(),
        report.wall_s
    );
    out
}
