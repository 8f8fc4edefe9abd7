//! `inhand ablate --factorial`: what the paper leaves open, crossed. The paper's controller
//! (the paper preset, step references) on its cylinder's translate-y at its noise (σ_p 0.5 cm,
//! σ_f 0.3 N, white), over five factors: the reading of eq. 6's u (accumulated per-cycle steps
//! or a bounded offset from the measured angles), the force reading (the contact force's
//! normal component or its whole magnitude), when the force branch starts (the grasp or the
//! release), the engine and its friction cone (rapier; MuJoCo elliptic; MuJoCo pyramidal), and
//! the fingertips' spread along the cylinder (20, 22, 34 mm). Every cell runs the same seeds,
//! so cells compare episode by episode.
//!
//! Each cell is a config file in `DIR/configs/` (the paper preset's keys over a base file, if
//! one is given), so that any cell can be rerun by hand.

use super::mechanism::{self, RunTrace};
use crate::settings::Settings;
use crate::shard::{Batch, run_study};
use crate::sweep::stats::{FailureCounts, LevelStats, Rate, median};
use inhand_frames::component::Engine;
use inhand_launcher::bad_input::BadInput;
use inhand_launcher::batch::EpisodeResult;
use inhand_launcher::launcher::{LaunchError, batch_run};
use inhand_model::config::{Preset, Reference};
use inhand_recorder::Failure;
use inhand_runtime::RunOptions;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The paper's noise for the factorial: Exp2's middle, σ_p 0.5 cm and σ_f 0.3 N.
pub const NOISE: (f64, f64) = (0.005, 0.3);

/// One level of one factor: its name in tables, the config keys it sets, and the engine it
/// runs on (the engine factor only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Level {
    pub name: &'static str,
    pub keys: &'static [(&'static str, &'static str, &'static str)],
    pub engine: Option<Engine>,
}

const fn level(name: &'static str, keys: &'static [(&'static str, &'static str, &'static str)]) -> Level {
    Level { name, keys, engine: None }
}

pub const READINGS: [Level; 2] = [
    level("accumulate", &[("controller", "accumulate_targets", "true")]),
    level("offset", &[("controller", "accumulate_targets", "false")]),
];
pub const FORCES: [Level; 2] = [
    level("normal", &[("sensing", "force_reading", "\"normal\"")]),
    level("total", &[("sensing", "force_reading", "\"total\"")]),
];
pub const BRANCHES: [Level; 2] = [
    level("from-grasp", &[("controller", "force_branch_from", "\"grasp\"")]),
    level("from-release", &[("controller", "force_branch_from", "\"release\"")]),
];
pub const ENGINES: [Level; 3] = [
    Level { name: "rapier", keys: &[], engine: Some(Engine::Rapier) },
    Level {
        name: "mujoco-elliptic",
        keys: &[("engine", "friction_cone", "\"elliptic\"")],
        engine: Some(Engine::Mujoco),
    },
    Level {
        name: "mujoco-pyramidal",
        keys: &[("engine", "friction_cone", "\"pyramidal\"")],
        engine: Some(Engine::Mujoco),
    },
];
pub const SPREADS: [Level; 3] = [
    level("20mm", &[("grasp", "finger_spread_m", "0.020")]),
    level("22mm", &[("grasp", "finger_spread_m", "0.022")]),
    level("34mm", &[("grasp", "finger_spread_m", "0.034")]),
];

/// One cell: a level of each factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    pub reading: Level,
    pub force: Level,
    pub branch: Level,
    pub engine: Level,
    pub spread: Level,
}

impl Cell {
    pub fn name(&self) -> String {
        self.levels().map(|l| l.name).join("_")
    }

    fn levels(&self) -> [Level; 5] {
        [self.reading, self.force, self.branch, self.engine, self.spread]
    }

    fn sim(&self) -> Engine {
        self.engine.engine.expect("engine levels name their engine")
    }
}

/// Every cell of the engines named (all three by default), in a fixed order.
pub fn cells(engines: &[&str]) -> Result<Vec<Cell>, LaunchError> {
    let names: Vec<&str> = ENGINES.iter().map(|l| l.name).collect();
    for name in engines {
        if !names.contains(name) {
            return Err(LaunchError::rule(format!("--engines {name}: not one of {}", names.join(", "))));
        }
    }
    let mut cells = Vec::new();
    for engine in ENGINES.into_iter().filter(|e| engines.is_empty() || engines.contains(&e.name)) {
        for reading in READINGS {
            for force in FORCES {
                for branch in BRANCHES {
                    for spread in SPREADS {
                        cells.push(Cell { reading, force, branch, engine, spread });
                    }
                }
            }
        }
    }
    Ok(cells)
}

/// What `inhand ablate --factorial` is asked to do.
#[derive(Debug, Clone)]
pub struct FactorialPlan {
    pub out: PathBuf,
    pub runs_per_cell: usize,
    pub jobs: usize,
    pub cells: Vec<Cell>,
    pub base_file: Option<PathBuf>,
}

/// One cell's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct CellRow {
    pub cell: String,
    pub reading: String,
    pub force_reading: String,
    pub force_branch: String,
    pub engine: String,
    pub spread: String,
    pub config_file: String,
    pub runs: usize,
    pub successes: usize,
    /// successes / (runs − grasp failures), the paper's rate.
    pub paper_rate: Rate,
    pub rate_all_runs: Rate,
    pub failures: FailureCounts,
    /// Runs that ended above the bound without a failure class.
    pub inaccurate: usize,
    /// Mean final error of the runs past the grasp, failed ones included, and of the runs
    /// that collided only (did the object still track?).
    pub final_error_mean: Option<f64>,
    pub collided_final_error_mean: Option<f64>,
    /// The mechanism, from the episode logs (kept for every failed run; none in a merged
    /// study, whose logs stay in its parts' directories). Runs whose fingertips came together
    /// after being apart (at 20 mm they touch from the start), whatever their failure class.
    pub runs_with_finger_contact: usize,
    /// Their first finger–finger contact: the median over the runs of the time from the
    /// release, and from the step (negative: before it), seconds.
    pub first_collision_after_release_s: Option<f64>,
    pub first_collision_after_step_s: Option<f64>,
    /// The median over those runs of each outer contact's mean speed along the cylinder
    /// towards the other in the 100 ms before the first contact (mm/s).
    pub inward_slide_mm_s: Option<f64>,
    /// The median over those runs of the outer fingers' mean |∫Δf| / limit in that window.
    pub integral_share: Option<f64>,
    /// The median over the cell's logged runs of how often a fingertip's contact ended during
    /// the grasp (all fingers together): a grasp that makes and breaks its contacts.
    pub grasp_contact_breaks: Option<f64>,
    /// Logged runs whose replayed commands were not the recorded ones (their integrals are not
    /// the run's): 0 expected.
    pub replays_inexact: usize,
    /// Each sample's median over the cell's logged runs, for the figures.
    #[serde(skip)]
    pub median_trace: Option<mechanism::RunTrace>,
}

/// Each sample's median over runs of the same timing (None without a run).
fn median_trace(traces: &[RunTrace]) -> Option<RunTrace> {
    let first = traces.first()?;
    let n = traces.iter().map(|t| t.t_s.len()).min()?;
    let at = |k: usize, f: fn(&RunTrace) -> &Vec<f64>| {
        median(traces.iter().map(|t| f(t)[k]).filter(|v| v.is_finite()).collect()).unwrap_or(f64::NAN)
    };
    Some(RunTrace {
        t_s: first.t_s[..n].to_vec(),
        gap_mm: (0..n).map(|k| at(k, |t| &t.gap_mm)).collect(),
        outer_span_mm: (0..n).map(|k| at(k, |t| &t.outer_span_mm)).collect(),
        integral_share: (0..n).map(|k| at(k, |t| &t.integral_share)).collect(),
        release_s: first.release_s,
        step_s: first.step_s,
        first_collision_s: None,
        replay_exact: traces.iter().all(|t| t.replay_exact),
        grasp_contact_breaks: 0,
    })
}

/// `factorial.json`.
#[derive(Debug, Clone, Serialize)]
pub struct FactorialReport {
    pub object: &'static str,
    pub motion: &'static str,
    pub reference: &'static str,
    pub pos_noise_m: f64,
    pub force_noise_n: f64,
    pub runs_per_cell: usize,
    pub seeds: Vec<u64>,
    pub rows: Vec<CellRow>,
    /// The paper's own 200 runs: its rate past the grasp.
    pub paper: Rate,
    pub wall_s: f64,
}

/// Where a cell's config file is written.
fn config_path(plan: &FactorialPlan, cell: &Cell) -> PathBuf {
    plan.out.join("configs").join(format!("{}.toml", cell.name()))
}

fn config_file(plan: &FactorialPlan, cell: &Cell) -> Result<PathBuf, LaunchError> {
    let keys: Vec<(&str, &str, toml::Value)> = cell
        .levels()
        .iter()
        .flat_map(|l| l.keys.iter())
        .map(|(section, key, value)| (*section, *key, value.parse().expect("the levels' values are TOML")))
        .collect();
    let file = config_path(plan, cell);
    let note = format!("inhand ablate --factorial: cell {} over the paper preset", cell.name());
    crate::settings::write_config(plan.base_file.as_deref(), &keys, &file, &note)?;
    Ok(file)
}

/// The seeds every cell runs.
fn seeds(runs: usize) -> Vec<u64> {
    (1..=runs as u64).collect()
}

/// Every cell's episodes, in cell order.
fn launches(plan: &FactorialPlan) -> Result<Vec<RunOptions>, LaunchError> {
    let tag = inhand_runtime::run::fresh_run_id();
    let mut launches = Vec::new();
    for (c, cell) in plan.cells.iter().enumerate() {
        let settings = Settings {
            preset: Preset::Paper,
            config: Some(config_file(plan, cell)?),
            reference: Some(Reference::Step),
            ..Settings::default()
        };
        settings.resolve().map_err(|e| LaunchError::BadInput(BadInput::input(format!("cell {}", cell.name()), e)))?;
        for (r, seed) in seeds(plan.runs_per_cell).into_iter().enumerate() {
            let episode = settings.episode("cylinder", "translate-y", NOISE, seed);
            let out = plan.out.join(cell.name()).join(format!("run-{:02}", r + 1));
            let run = batch_run(episode, out, format!("{tag}f{c}r{r}"));
            launches.push(RunOptions { sim: cell.sim(), ..run });
        }
    }
    Ok(launches)
}

/// Runs the factorial (or a part of it, or reports merged parts); writes `factorial.json`
/// and `factorial.md` into the plan's directory.
pub fn run(plan: &FactorialPlan, batch: Batch) -> Result<Option<FactorialReport>, LaunchError> {
    let started = std::time::Instant::now();
    let launches = launches(plan)?;
    let Some(study) = run_study(&launches, plan.jobs, "factorial", batch, &plan.out)? else {
        return Ok(None);
    };
    let seeds = seeds(plan.runs_per_cell);
    let rows = plan
        .cells
        .iter()
        .zip(launches.chunks(plan.runs_per_cell).zip(study.results.chunks(plan.runs_per_cell)))
        .map(|(cell, (launches, results))| row(plan, cell, &seeds, launches, results))
        .collect();
    let report = FactorialReport {
        object: "cylinder",
        motion: "translate-y",
        reference: Reference::Step.name(),
        pos_noise_m: NOISE.0,
        force_noise_n: NOISE.1,
        runs_per_cell: plan.runs_per_cell,
        seeds,
        rows,
        paper: super::paper_rate(),
        wall_s: study.wall_s(started),
    };
    write(&report, &plan.out)?;
    Ok(Some(report))
}

fn row(
    plan: &FactorialPlan,
    cell: &Cell,
    seeds: &[u64],
    launches: &[RunOptions],
    results: &[EpisodeResult],
) -> CellRow {
    let stats = LevelStats::new(NOISE.0, NOISE.1, seeds, results);
    let traces: Vec<RunTrace> =
        launches.iter().filter_map(|launch| mechanism::trace(&launch.out_dir().join("episode.log"))).collect();
    let touched: Vec<_> = traces.iter().filter(|t| t.first_collision_s.is_some()).map(RunTrace::mechanism).collect();
    let median_of = |f: fn(&mechanism::RunMechanism) -> Option<f64>| median(touched.iter().filter_map(f).collect());
    let collided: Vec<f64> = results
        .iter()
        .filter_map(EpisodeResult::summary)
        .filter(|s| s.outcome.failure == Some(Failure::FingerCollision))
        .map(|s| s.outcome.final_error_ratio)
        .collect();
    CellRow {
        cell: cell.name(),
        reading: cell.reading.name.into(),
        force_reading: cell.force.name.into(),
        force_branch: cell.branch.name.into(),
        engine: cell.engine.name.into(),
        spread: cell.spread.name.into(),
        config_file: config_path(plan, cell).display().to_string(),
        runs: stats.runs,
        successes: stats.successes,
        paper_rate: stats.paper_rate,
        rate_all_runs: stats.rate_all_runs,
        failures: stats.failures,
        inaccurate: stats.inaccurate,
        final_error_mean: stats.final_error_mean,
        collided_final_error_mean: crate::sweep::stats::mean_and_variance(&collided).0,
        runs_with_finger_contact: touched.len(),
        first_collision_after_release_s: median_of(|m| m.first_collision_after_release_s),
        first_collision_after_step_s: median_of(|m| m.first_collision_after_step_s),
        inward_slide_mm_s: median_of(|m| m.inward_slide_mm_s),
        integral_share: median_of(|m| m.integral_share),
        grasp_contact_breaks: median(traces.iter().map(|t| t.grasp_contact_breaks as f64).collect()),
        replays_inexact: traces.iter().filter(|t| !t.replay_exact).count(),
        median_trace: median_trace(&traces),
    }
}

/// Writes `factorial.json` and `factorial.md`.
pub fn write(report: &FactorialReport, dir: &Path) -> Result<(), LaunchError> {
    let fail = |file: &Path, e: String| LaunchError::Summary(format!("{}: {e}", file.display()));
    std::fs::create_dir_all(dir).map_err(|e| fail(dir, e.to_string()))?;
    let json = dir.join("factorial.json");
    let text = serde_json::to_string_pretty(report).expect("the report serialises");
    std::fs::write(&json, text + "\n").map_err(|e| fail(&json, e.to_string()))?;
    let page = dir.join("factorial.md");
    std::fs::write(&page, markdown(report)).map_err(|e| fail(&page, e.to_string()))?;
    figures(report, dir).map_err(|(file, e)| fail(&file, e))
}

/// The cells the figures show: both readings on every engine, at the paper's normal reading,
/// the force branch from the grasp and 22 mm.
fn figure_rows(report: &FactorialReport) -> Vec<(&CellRow, &RunTrace)> {
    report
        .rows
        .iter()
        .filter(|r| r.force_reading == "normal" && r.force_branch == "from-grasp" && r.spread == "22mm")
        .filter_map(|r| Some((r, r.median_trace.as_ref()?)))
        .collect()
}

/// One of a trace's sampled series.
type TraceField = fn(&RunTrace) -> &Vec<f64>;

/// `mechanism-gap.svg`, `mechanism-slide.svg` and `mechanism-integral.svg`: each figure cell's
/// median trace over its runs (none in a merged study).
fn figures(report: &FactorialReport, dir: &Path) -> Result<(), (PathBuf, String)> {
    use plotters::style::{BLACK, BLUE, CYAN, GREEN, MAGENTA, RED};
    let rows = figure_rows(report);
    let Some((_, first)) = rows.first() else { return Ok(()) };
    let colours = [RED, BLUE, GREEN, MAGENTA, CYAN, BLACK];
    let when = match (first.release_s, first.step_s) {
        (Some(r), Some(s)) => format!(" (released at {r:.1} s, the step at {s:.1} s)"),
        _ => String::new(),
    };
    let figures: [(&str, &str, TraceField); 3] = [
        ("mechanism-gap.svg", "smallest gap between adjacent fingertips (mm)", |t| &t.gap_mm),
        ("mechanism-slide.svg", "first to ring contact along the cylinder (mm)", |t| &t.outer_span_mm),
        ("mechanism-integral.svg", "outer fingers' |force integral| / limit", |t| &t.integral_share),
    ];
    for (file, y_label, values) in figures {
        let lines: Vec<inhand_recorder::Line> = rows
            .iter()
            .zip(colours.iter().cycle())
            .map(|((row, trace), colour)| {
                let points = trace.t_s.iter().zip(values(trace)).filter(|(_, v)| v.is_finite());
                (format!("{} {}", row.reading, row.engine), points.map(|(t, v)| (*t, *v)).collect(), *colour)
            })
            .collect();
        let path = dir.join(file);
        let title = format!("the cells' median over their runs{when}");
        inhand_recorder::overlay_svg(&path, &title, "simulated time (s)", y_label, &lines).map_err(|e| (path, e))?;
    }
    Ok(())
}

/// The table, best cells (the paper's rate) first, the paper's row last.
pub fn table(report: &FactorialReport) -> String {
    let mut rows: Vec<&CellRow> = report.rows.iter().collect();
    rows.sort_by(|a, b| {
        let key = |r: &CellRow| (r.paper_rate.rate.unwrap_or(-1.0), r.rate_all_runs.rate.unwrap_or(-1.0));
        key(b).partial_cmp(&key(a)).unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut md = String::new();
    let _ = writeln!(
        md,
        "| u | force reading | force branch | engine | spread | paper's rate [95 %] | over all runs [95 %] | grasp | collision | surface | lost | error > 0.2 | mean final error | collided runs' final error | runs with fingertips touching | first touch after the release / the step (s, median) | outer contacts' slide towards each other (mm/s) | outer integrals / limit | contacts ended in the grasp (median) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let opt = |v: Option<f64>| v.map_or_else(|| "-".to_string(), |v| format!("{v:.3}"));
    for r in rows {
        let f = &r.failures;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.reading,
            r.force_reading,
            r.force_branch,
            r.engine,
            r.spread,
            r.paper_rate.display(),
            r.rate_all_runs.display(),
            f.grasp,
            f.finger_collision,
            f.surface_change,
            f.object_lost,
            r.inaccurate,
            opt(r.final_error_mean),
            opt(r.collided_final_error_mean),
            r.runs_with_finger_contact,
            match (r.first_collision_after_release_s, r.first_collision_after_step_s) {
                (Some(a), Some(b)) => format!("{a:.3} / {b:+.3}"),
                _ => "-".into(),
            },
            r.inward_slide_mm_s.map_or_else(|| "-".to_string(), |v| format!("{v:.1}")),
            r.integral_share.map_or_else(|| "-".to_string(), |v| format!("{v:.2}")),
            r.grasp_contact_breaks.map_or_else(|| "-".to_string(), |v| format!("{v:.0}")),
        );
    }
    let _ = writeln!(
        md,
        "| the paper (Vortex, its own runs) | | | | | {} | {} | 19 | 22 | 1 | – | – | below 0.2 | – | – | – | – | – | – |",
        report.paper.display(),
        Rate::new(report.paper.successes, 200).display(),
    );
    md
}

fn markdown(report: &FactorialReport) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# inhand ablate --factorial: what the paper's planner needs to work\n");
    let _ = writeln!(
        md,
        "The paper preset (its centroid planner, raw readings, step references) on the cylinder's 5 mm translate-y, σ_p = {} cm and σ_f = {} N (white), {} runs per cell on seeds {}–{} (the same in every cell). Rates with 95 % Wilson intervals. {:.0} s.\n",
        report.pos_noise_m * 100.0,
        report.force_noise_n,
        report.runs_per_cell,
        report.seeds.first().copied().unwrap_or(0),
        report.seeds.last().copied().unwrap_or(0),
        report.wall_s
    );
    md.push_str(&table(report));
    let _ = writeln!(
        md,
        "\nThe paper's row is its own (Vortex, its hand, Exp1 + Exp2's 200 runs over all noise levels); a cell is one noise level of its Exp2."
    );
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cells_cross_every_level_once() {
        let all = cells(&[]).unwrap();
        assert_eq!(all.len(), 2 * 2 * 2 * 3 * 3);
        let mut names: Vec<String> = all.iter().map(Cell::name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), all.len());
        assert_eq!(cells(&["rapier"]).unwrap().len(), 24);
        assert!(cells(&["bullet"]).unwrap_err().to_string().contains("--engines bullet"));
        // Every cell's config file is valid over the paper preset.
        let dir = std::env::temp_dir().join(format!("inhand-factorial-{}", std::process::id()));
        let plan = FactorialPlan { out: dir.clone(), runs_per_cell: 1, jobs: 1, cells: all.clone(), base_file: None };
        for cell in &all {
            let file = config_file(&plan, cell).unwrap();
            let config = Settings { preset: Preset::Paper, config: Some(file), ..Settings::default() }.resolve();
            assert!(config.is_ok(), "{}: {:?}", cell.name(), config.err());
        }
        let offset_release_total = all
            .iter()
            .find(|c| c.name() == "offset_total_from-release_mujoco-pyramidal_20mm")
            .map(|c| Settings {
                preset: Preset::Paper,
                config: Some(config_file(&plan, c).unwrap()),
                ..Settings::default()
            })
            .unwrap()
            .resolve()
            .unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        let c = &offset_release_total;
        assert!(!c.controller.accumulate_targets);
        assert_eq!(c.controller.force_branch_from, inhand_model::config::ForceBranchStart::Release);
        assert_eq!(c.sensing.force_reading, inhand_model::config::ForceReading::Total);
        assert_eq!(c.engine.friction_cone, inhand_model::config::FrictionCone::Pyramidal);
        assert_eq!(c.grasp.finger_spread_m, 0.020);
    }
}
