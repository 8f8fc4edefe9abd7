//! `inhand crossval`: the same episodes on every engine (rapier, PyBullet, MuJoCo), compared
//! pairwise, so that a result that holds in only one physics engine shows up, and with three
//! engines, which one is the odd one out. Each episode is a full `inhand run` of each engine
//! with the same scenario, seed and controller; their object trajectories, contact forces and
//! loop rates are compared from the episode logs.

use crate::settings::Settings;
use inhand_frames::{FINGERS, Phase};
use inhand_launcher::batch::{EpisodeResult, run_all};
use inhand_launcher::launcher::{LaunchError, batch_run};
use inhand_model::task::Task;
use inhand_recorder::Summary;
use inhand_recorder::{LogRecord, read_log};
use inhand_recorder::{Trajectory, overlay_svg};
use inhand_runtime::Engine as Simulator;
use inhand_runtime::RunOptions;
use plotters::style::{BLUE, GREEN, MAGENTA, RED, RGBColor};
use serde::Serialize;
use std::path::{Path, PathBuf};

pub const DEFAULT_OBJECTS: [&str; 3] = ["sphere", "cylinder", "box"];
pub const DEFAULT_MOTIONS: [&str; 3] = ["translate-y", "rotate-y", "figure-eight"];

/// Two engines agree on an episode when their object trajectories stay within this fraction
/// of the motion's scale of each other (the goal set for every pair of engines).
pub const AGREEMENT_RATIO: f64 = 0.1;

#[derive(Debug, Clone)]
pub struct CrossvalPlan {
    pub out: PathBuf,
    pub objects: Vec<String>,
    pub motions: Vec<String>,
    pub engines: Vec<Simulator>,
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

/// One engine's run of an episode.
#[derive(Debug, Clone, Serialize)]
pub struct EngineRun {
    pub engine: Simulator,
    pub summary: Option<Summary>,
    pub forces: Option<ForceStats>,
    /// Control cycles per second of wall time, from the first to the last state's send stamp.
    pub cycles_per_s: Option<f64>,
    /// Median time from a command's arrival at the simulator to its next state's send: the
    /// engine's step with its sensing and publishing, in microseconds.
    pub sim_step_p50_us: Option<f64>,
    /// What the launcher saw of a run that failed as a run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

impl EngineRun {
    fn successful(&self) -> bool {
        self.summary.as_ref().is_some_and(|s| s.outcome.success)
    }
}

/// Two engines' runs of an episode, compared.
#[derive(Debug, Clone, Serialize)]
pub struct EnginePair {
    pub engines: [Simulator; 2],
    /// Largest difference between the two object trajectories over the manipulate phase,
    /// over the motion's scale (metres for translations, radians for rotations).
    pub trajectory_diff_max_ratio: Option<f64>,
    pub trajectory_diff_rms_ratio: Option<f64>,
    /// The second engine's mean total contact force over the first's.
    pub mean_total_force_ratio: Option<f64>,
}

impl EnginePair {
    fn has(&self, engine: Simulator) -> bool {
        self.engines.contains(&engine)
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct CrossvalEpisode {
    pub object: String,
    pub motion: String,
    /// One run per engine, in the plan's order.
    pub runs: Vec<EngineRun>,
    /// Every pair of engines, in the plan's order.
    pub pairs: Vec<EnginePair>,
    /// The engine whose trajectory differs from all the others (by more than the agreement
    /// ratio) while those agree with each other: the referee's call, with three engines or more.
    pub odd_one_out: Option<Simulator>,
}

/// The largest trajectory difference of one pair of engines over all episodes.
#[derive(Debug, Clone, Serialize)]
pub struct WorstPair {
    pub engines: [Simulator; 2],
    /// None when a run of the pair left no log.
    pub trajectory_diff_max_ratio: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct CrossvalReport {
    pub engines: Vec<Simulator>,
    pub episodes: Vec<CrossvalEpisode>,
    /// Episodes every engine succeeded on.
    pub all_successful: usize,
    /// Per engine, in the plan's order, the episodes it succeeded on.
    pub successful: Vec<usize>,
    /// Per pair of engines, the largest trajectory difference over every episode.
    pub worst_pairs: Vec<WorstPair>,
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
    RunOptions { sim, ..batch_run(episode, out, inhand_runtime::run::fresh_run_id()) }
}

/// Every pair of the plan's engines, as indices, in order.
fn pairs_of(engines: usize) -> Vec<(usize, usize)> {
    (0..engines).flat_map(|i| (i + 1..engines).map(move |j| (i, j))).collect()
}

/// Runs every (object, motion) on every engine; writes DIR/crossval.json and one overlaid
/// trajectory plot per episode.
pub fn run(plan: &CrossvalPlan) -> Result<CrossvalReport, LaunchError> {
    let started = std::time::Instant::now();
    let episodes_planned: Vec<(String, String)> =
        plan.objects.iter().flat_map(|o| plan.motions.iter().map(move |m| (o.clone(), m.clone()))).collect();
    let launches: Vec<RunOptions> =
        episodes_planned.iter().flat_map(|(o, m)| plan.engines.iter().map(|&sim| launch_of(plan, o, m, sim))).collect();
    let results = run_all(&launches, plan.jobs, "crossval")?;
    let n = plan.engines.len();
    let mut episodes = Vec::new();
    for (k, (object, motion)) in episodes_planned.iter().enumerate() {
        let task = Task::from_name(motion).ok_or_else(|| LaunchError::rule(format!("--motion {motion}")))?;
        let mut runs = Vec::new();
        let mut logs = Vec::new();
        for (e, &engine) in plan.engines.iter().enumerate() {
            let result = &results[n * k + e];
            let log = read_log(&launches[n * k + e].out_dir().join("episode.log")).ok();
            let records = log.as_ref().map(|l| l.records.as_slice());
            runs.push(EngineRun {
                engine,
                summary: result.summary().cloned(),
                forces: records.map(force_stats),
                cycles_per_s: records.map(loop_rate),
                sim_step_p50_us: records.map(sim_step_p50_us),
                error: match result {
                    EpisodeResult::Failed { message, .. } => Some(message.clone()),
                    EpisodeResult::Finished(_) => None,
                },
            });
            logs.push(log);
        }
        let pairs: Vec<EnginePair> = pairs_of(n)
            .into_iter()
            .map(|(i, j)| {
                let (a, b) = (logs[i].as_ref(), logs[j].as_ref());
                let (max, rms) =
                    a.zip(b).map_or((None, None), |(a, b)| trajectory_difference(&a.records, &b.records, task));
                let force_ratio = runs[i].forces.as_ref().zip(runs[j].forces.as_ref());
                EnginePair {
                    engines: [plan.engines[i], plan.engines[j]],
                    trajectory_diff_max_ratio: max,
                    trajectory_diff_rms_ratio: rms,
                    mean_total_force_ratio: force_ratio.map(|(a, b)| b.mean_total_n / a.mean_total_n),
                }
            })
            .collect();
        let plotted: Vec<(Simulator, &[LogRecord])> = plan
            .engines
            .iter()
            .zip(&logs)
            .filter_map(|(&e, l)| l.as_ref().map(|l| (e, l.records.as_slice())))
            .collect();
        let plot = plan.out.join(format!("{}.svg", episode_name(object, motion)));
        if let Err(e) = plot_engines(&plot, object, task, &plotted) {
            tracing::warn!("crossval plot of {object} {motion}: {e}");
        }
        let odd_one_out = odd_one_out(&plan.engines, &pairs);
        episodes.push(CrossvalEpisode { object: object.clone(), motion: motion.clone(), runs, pairs, odd_one_out });
    }
    let all_successful = episodes.iter().filter(|e| e.runs.iter().all(EngineRun::successful)).count();
    let successful = (0..n).map(|e| episodes.iter().filter(|ep| ep.runs[e].successful()).count()).collect();
    let worst_pairs = pairs_of(n)
        .into_iter()
        .enumerate()
        .map(|(p, (i, j))| {
            let diffs: Option<Vec<f64>> = episodes.iter().map(|e| e.pairs[p].trajectory_diff_max_ratio).collect();
            WorstPair {
                engines: [plan.engines[i], plan.engines[j]],
                trajectory_diff_max_ratio: diffs.map(|d| d.into_iter().fold(0.0, f64::max)),
            }
        })
        .collect();
    let report = CrossvalReport {
        engines: plan.engines.clone(),
        episodes,
        all_successful,
        successful,
        worst_pairs,
        wall_s: started.elapsed().as_secs_f64(),
    };
    let json = serde_json::to_string_pretty(&report).expect("report serialises");
    std::fs::write(plan.out.join("crossval.json"), json)
        .map_err(|e| LaunchError::Summary(format!("{}: {e}", plan.out.join("crossval.json").display())))?;
    Ok(report)
}

/// The engine that disagrees with every other while they agree with each other: each of its
/// pairs differs by more than the agreement ratio and by more than twice the largest
/// difference among the others.
fn odd_one_out(engines: &[Simulator], pairs: &[EnginePair]) -> Option<Simulator> {
    if engines.len() < 3 {
        return None;
    }
    engines.iter().copied().find(|&odd| {
        let (with, without): (Vec<&EnginePair>, Vec<&EnginePair>) = pairs.iter().partition(|p| p.has(odd));
        let others: Option<Vec<f64>> = without.iter().map(|p| p.trajectory_diff_max_ratio).collect();
        let Some(others) = others.map(|d| d.into_iter().fold(0.0, f64::max)) else { return false };
        with.iter().all(|p| p.trajectory_diff_max_ratio.is_some_and(|d| d > AGREEMENT_RATIO && d > 2.0 * others))
    })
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

fn color_of(engine: Simulator) -> RGBColor {
    match engine {
        Simulator::Rapier => BLUE,
        Simulator::Pybullet => GREEN,
        Simulator::Mujoco => MAGENTA,
        Simulator::MujocoPy => RGBColor(255, 140, 0),
    }
}

/// Every engine's achieved trajectory and the reference, overlaid.
fn plot_engines(path: &Path, object: &str, task: Task, runs: &[(Simulator, &[LogRecord])]) -> Result<(), String> {
    let trajectory = |records: &[LogRecord]| {
        let mut t = Trajectory::default();
        for r in records {
            if let Some(command) = &r.command {
                t.add(&r.truth, command);
            }
        }
        t.lines(task)
    };
    let lines: Vec<_> = runs.iter().map(|(engine, records)| (*engine, trajectory(records))).collect();
    let Some((_, first)) = lines.first() else { return Ok(()) };
    let (x_label, y_label, reference) = (first.x_label, first.y_label, first.reference.clone());
    let mut series: Vec<_> =
        lines.into_iter().map(|(engine, l)| (engine.name().to_string(), l.achieved, color_of(engine))).collect();
    series.push(("reference".to_string(), reference, RED));
    let names: Vec<&str> = runs.iter().map(|(e, _)| e.name()).collect();
    overlay_svg(path, &format!("{object} {}: {}", task.name(), names.join(" vs ")), x_label, y_label, &series)
}

/// The tables `inhand crossval` prints: each engine's run, then each pair's differences.
pub fn table(report: &CrossvalReport) -> String {
    let opt = |v: Option<f64>, d: usize| v.map_or_else(|| "-".to_string(), |v| format!("{v:.d$}"));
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
    let mut out = format!(
        "{:<10} {:<13} {:<9} {:>8} {:>8} {:>8} {:>8} {:>8} {:>7}  {}\n",
        "object", "motion", "engine", "outcome", "max err", "force", "force sd", "cyc/s", "step", "worst joint"
    );
    for e in &report.episodes {
        for r in &e.runs {
            out += &format!(
                "{:<10} {:<13} {:<9} {:>8} {:>8} {:>8} {:>8} {:>8} {:>7}  {}\n",
                e.object,
                e.motion,
                r.engine.name(),
                outcome(&r.summary),
                opt(r.summary.as_ref().map(|s| s.outcome.max_tracking_error_ratio), 3),
                opt(r.forces.as_ref().map(|f| f.mean_total_n), 2),
                opt(r.forces.as_ref().map(|f| f.std_total_n), 2),
                opt(r.cycles_per_s, 0),
                opt(r.sim_step_p50_us, 0),
                r.summary.as_ref().map_or_else(|| "-".to_string(), |s| crate::worst_joint_text(&s.joint_margins)),
            );
        }
    }
    out += &format!(
        "\n{:<10} {:<13} {:<17} {:>8} {:>8} {:>11}  {}\n",
        "object", "motion", "pair", "diff max", "diff rms", "force ratio", "odd one out"
    );
    for e in &report.episodes {
        for (k, p) in e.pairs.iter().enumerate() {
            let odd = if k == 0 { e.odd_one_out.map_or("-", Simulator::name) } else { "" };
            out += &format!(
                "{:<10} {:<13} {:<17} {:>8} {:>8} {:>11}  {}\n",
                e.object,
                e.motion,
                format!("{}-{}", p.engines[0].name(), p.engines[1].name()),
                opt(p.trajectory_diff_max_ratio, 3),
                opt(p.trajectory_diff_rms_ratio, 3),
                opt(p.mean_total_force_ratio, 2),
                odd,
            );
        }
    }
    let per_engine: Vec<String> =
        report.engines.iter().zip(&report.successful).map(|(e, n)| format!("{} {n}", e.name())).collect();
    out += &format!(
        "every engine successful: {}/{} ({}) in {:.1} s",
        report.all_successful,
        report.episodes.len(),
        per_engine.join(", "),
        report.wall_s
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(a: Simulator, b: Simulator, diff: f64) -> EnginePair {
        EnginePair {
            engines: [a, b],
            trajectory_diff_max_ratio: Some(diff),
            trajectory_diff_rms_ratio: Some(diff / 2.0),
            mean_total_force_ratio: Some(1.0),
        }
    }

    #[test]
    fn the_odd_one_out_differs_from_both_others_while_they_agree() {
        use Simulator::{Mujoco, Pybullet, Rapier};
        let engines = Simulator::DISTINCT;
        let call = |rp, rm, pm| {
            odd_one_out(&engines, &[pair(Rapier, Pybullet, rp), pair(Rapier, Mujoco, rm), pair(Pybullet, Mujoco, pm)])
        };
        assert_eq!(call(0.19, 0.03, 0.18), Some(Pybullet));
        assert_eq!(call(0.40, 0.41, 0.02), Some(Rapier));
        assert_eq!(call(0.02, 0.30, 0.31), Some(Mujoco));
        // All agree, or all differ, or the third differs but by less than twice the others' gap.
        assert_eq!(call(0.05, 0.04, 0.06), None);
        assert_eq!(call(0.5, 0.6, 0.7), None);
        assert_eq!(call(0.15, 0.09, 0.16), None);
        // Two engines: no referee.
        assert_eq!(odd_one_out(&[Rapier, Pybullet], &[pair(Rapier, Pybullet, 0.5)]), None);
    }
}
