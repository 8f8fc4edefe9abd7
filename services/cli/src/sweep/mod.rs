//! `inhand sweep`: the paper's noise-sensitivity experiments (§4, Fig. 10–12). Every level runs
//! `runs` episodes of the cylinder's 0.5 cm step along y, with distinct recorded seeds. The
//! reference is the paper's step unless the settings name another shape.

pub mod plot;
pub mod stats;

use crate::batch::EpisodeResult;
use crate::batch::run_all;
use crate::launcher::{LaunchError, batch_run};
use crate::settings::Settings;
use inhand_shared::RunOptions;
use inhand_shared::config::Reference;
use serde::{Deserialize, Serialize};
use stats::{LevelStats, Rate};
use std::path::{Path, PathBuf};

/// The two experiments of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Experiment {
    /// σ_f = 0, σ_p = 0.1 … 1.0 cm in 0.1 cm steps.
    Exp1,
    /// σ_p = 0.5 cm, σ_f = 0.1 … 1.0 N in 0.1 N steps.
    Exp2,
}

impl Experiment {
    pub fn name(self) -> &'static str {
        match self {
            Self::Exp1 => "exp1",
            Self::Exp2 => "exp2",
        }
    }

    /// The (σ_p in metres, σ_f in newtons) of each level.
    pub fn levels(self) -> Vec<(f64, f64)> {
        (1..=10)
            .map(|k| {
                let step = k as f64 / 10.0;
                match self {
                    Self::Exp1 => (step * 0.01, 0.0),
                    Self::Exp2 => (0.005, step),
                }
            })
            .collect()
    }

    /// The noise level the x axis of its plots shows, in the paper's units (cm or N).
    pub fn swept_value(self, level: &LevelStats) -> f64 {
        match self {
            Self::Exp1 => level.pos_noise_m * 100.0,
            Self::Exp2 => level.force_noise,
        }
    }

    pub fn swept_label(self) -> &'static str {
        match self {
            Self::Exp1 => "contact position noise σ_p (cm), σ_f = 0",
            Self::Exp2 => "contact force noise σ_f (N), σ_p = 0.5 cm",
        }
    }
}

/// What a sweep is asked to do.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    pub exp: Experiment,
    pub runs: usize,
    pub jobs: usize,
    pub out: PathBuf,
    /// The first seed; run `r` of level `l` gets `first_seed + l·runs + r`.
    pub first_seed: u64,
    /// The controller; its reference is made the paper's step unless it names one.
    pub settings: Settings,
    pub peer_timeout_ms: u64,
    /// Keep every episode's log, not only those of failed episodes (4 MB each).
    pub keep_logs: bool,
}

/// `sweep.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SweepReport {
    pub exp: Experiment,
    pub object: String,
    pub motion: String,
    /// The controller's preset, the `--config` file over it, and the reference's shape.
    #[serde(default)]
    pub preset: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub config_file: Option<String>,
    #[serde(default)]
    pub reference: String,
    pub levels: Vec<LevelStats>,
    /// The paper's rate over every level: successes / (runs − grasp failures).
    pub overall_success_rate: Option<f64>,
    /// The same with its interval, and the rate over all runs.
    pub paper_rate: Rate,
    pub rate_all_runs: Rate,
    pub episodes: usize,
    pub wall_s: f64,
}

impl SweepPlan {
    /// The settings the episodes run with: the paper's step unless a reference is named.
    pub fn episode_settings(&self) -> Settings {
        self.settings.or_reference(Reference::Step)
    }
}

/// The episodes of a plan, level by level.
pub fn launches(plan: &SweepPlan) -> Vec<RunOptions> {
    let tag = inhand_shared::run::fresh_run_id();
    let settings = plan.episode_settings();
    let mut launches = Vec::new();
    for (l, noise) in plan.exp.levels().into_iter().enumerate() {
        for r in 0..plan.runs {
            let seed = plan.first_seed + (l * plan.runs + r) as u64;
            let episode = settings.episode("cylinder", "translate-y", noise, seed);
            let out = plan.out.join(format!("level-{:02}", l + 1)).join(format!("run-{:02}", r + 1));
            let run_id = format!("{tag}{}l{l}r{r}", plan.exp.name());
            launches.push(RunOptions { peer_timeout_ms: plan.peer_timeout_ms, ..batch_run(episode, out, run_id) });
        }
    }
    launches
}

/// Runs the sweep and writes `sweep.json` and its plots into the plan's directory.
pub fn run(plan: &SweepPlan) -> Result<SweepReport, LaunchError> {
    let started = std::time::Instant::now();
    let launches = launches(plan);
    let results = run_all(&launches, plan.jobs, plan.exp.name())?;
    let report = report_of(plan, &launches, &results, started.elapsed().as_secs_f64());
    write(&report, &plan.out)?;
    Ok(report)
}

/// The report of a plan's finished episodes (`launches` as [`launches`] made them); removes
/// the logs of successful episodes unless the plan keeps them.
pub fn report_of(plan: &SweepPlan, launches: &[RunOptions], results: &[EpisodeResult], wall_s: f64) -> SweepReport {
    if !plan.keep_logs {
        for (launch, result) in launches.iter().zip(results) {
            if result.success() {
                let _ = std::fs::remove_file(launch.out_dir().join("episode.log"));
            }
        }
    }
    let levels: Vec<LevelStats> = plan
        .exp
        .levels()
        .into_iter()
        .zip(results.chunks(plan.runs.max(1)))
        .zip(launches.chunks(plan.runs.max(1)))
        .map(|(((pos, force), results), launches)| {
            LevelStats::new(pos, force, &launches.iter().map(|l| l.episode.seed).collect::<Vec<_>>(), results)
        })
        .collect();
    let (paper_rate, rate_all_runs) = stats::overall_rates(&levels);
    let settings = plan.episode_settings();
    SweepReport {
        exp: plan.exp,
        object: "cylinder".into(),
        motion: "translate-y".into(),
        preset: settings.preset.name().into(),
        config_file: settings.file.as_ref().map(|f| f.display().to_string()),
        reference: settings.reference.unwrap_or_default().name().into(),
        overall_success_rate: paper_rate.rate,
        paper_rate,
        rate_all_runs,
        episodes: results.len(),
        levels,
        wall_s,
    }
}

/// Writes `sweep.json` and the three plots.
pub fn write(report: &SweepReport, dir: &Path) -> Result<(), LaunchError> {
    let fail = |file: &Path, e: String| LaunchError::Summary(format!("{}: {e}", file.display()));
    std::fs::create_dir_all(dir).map_err(|e| fail(dir, e.to_string()))?;
    let json = dir.join("sweep.json");
    let text = serde_json::to_string_pretty(report).expect("the report serialises");
    std::fs::write(&json, text + "\n").map_err(|e| fail(&json, e.to_string()))?;
    plot::write_all(report, dir).map_err(|(file, e)| fail(&file, e))
}

/// Reads a `sweep.json`.
pub fn read(path: &Path) -> anyhow::Result<SweepReport> {
    let text = std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}
