//! `inhand sweep`: the paper's noise-sensitivity experiments (§4, Fig. 10–12). Every level runs
//! `runs` episodes of the cylinder's 0.5 cm step along y, with distinct recorded seeds. The
//! reference is the paper's step unless the settings name another shape.

pub mod plot;
pub mod stats;

use crate::settings::Settings;
use crate::shard::{Batch, run_study};
use inhand_launcher::batch::EpisodeResult;
use inhand_launcher::launcher::{LaunchError, batch_run};
use inhand_model::config::Reference;
use inhand_runtime::{Engine, RunOptions};
use serde::{Deserialize, Serialize};
use stats::{LevelStats, Rate};
use std::path::{Path, PathBuf};

/// The two experiments of the paper, and six over the sensor models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Experiment {
    /// σ_f = 0, σ_p = 0.1 … 1.0 cm in 0.1 cm steps.
    Exp1,
    /// σ_p = 0.5 cm, σ_f = 0.1 … 1.0 N in 0.1 N steps.
    Exp2,
    /// The paper's σ (0.5 cm, 0.3 N) correlated over τ = 5 ms … 1 s.
    Correlation,
    /// Tactels 1 … 10 mm apart, no other noise.
    TactelPitch,
    /// Contact reported above 0.05 … 0.5 N, no other noise.
    Threshold,
    /// Each fingertip's readings lost 1 … 10 % of the time, in bursts of 1–20 ms (uniform),
    /// no other noise.
    Dropout,
    /// Readings and pose 2 … 20 ms late, no other noise.
    Latency,
    /// Fingertips sampled at 1000 … 50 Hz, no other noise.
    TactileRate,
    /// Fingertips sampled at 100 Hz, 0 … 50 ms late, no other noise.
    TactileLatency,
    /// Object pose sampled at 1000 … 10 Hz, no other noise.
    PoseRate,
    /// Object pose sampled at 30 Hz, 0 … 100 ms late, no other noise.
    PoseLatency,
    /// Object pose estimate noise 0.5 … 5 mm and 0.005 … 0.05 rad per axis, no other noise.
    PoseNoise,
}

/// One level of a sweep: the white noise, and the `[sensing]` keys it sets (typed as the
/// config file takes them).
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    pub noise: (f64, f64),
    pub sensing: Vec<(&'static str, toml::Value)>,
    /// The swept value, in the unit of the plots' x axis.
    pub swept: f64,
}

impl Experiment {
    pub fn name(self) -> &'static str {
        match self {
            Self::Exp1 => "exp1",
            Self::Exp2 => "exp2",
            Self::Correlation => "correlation",
            Self::TactelPitch => "tactel-pitch",
            Self::Threshold => "threshold",
            Self::Dropout => "dropout",
            Self::Latency => "latency",
            Self::PoseNoise => "pose-noise",
            Self::TactileRate => "tactile-rate",
            Self::TactileLatency => "tactile-latency",
            Self::PoseRate => "pose-rate",
            Self::PoseLatency => "pose-latency",
        }
    }

    /// The ten levels.
    pub fn levels(self) -> Vec<Level> {
        const TAUS_S: [f64; 10] = [0.005, 0.01, 0.02, 0.03, 0.05, 0.1, 0.2, 0.3, 0.5, 1.0];
        const TACTILE_HZ: [f64; 10] = [1000.0, 500.0, 333.0, 250.0, 200.0, 150.0, 125.0, 100.0, 75.0, 50.0];
        const TACTILE_LATENCY_MS: [f64; 10] = [0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 50.0];
        const POSE_HZ: [f64; 10] = [1000.0, 500.0, 200.0, 100.0, 60.0, 50.0, 30.0, 20.0, 15.0, 10.0];
        const POSE_LATENCY_MS: [f64; 10] = [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 100.0];
        (1..=10)
            .map(|k| {
                let step = k as f64 / 10.0;
                let sensed = |key: &'static str, value: toml::Value, swept: f64| Level {
                    noise: (0.0, 0.0),
                    sensing: vec![(key, value)],
                    swept,
                };
                let float = toml::Value::Float;
                let white = || vec![("correlation_time_s", float(0.0))];
                // A stream at a rate (its key), `latency_ms` late (its key).
                let late = |rate_key: &'static str, rate_hz: f64, latency_key: &'static str, latency_ms: f64| Level {
                    noise: (0.0, 0.0),
                    sensing: vec![(rate_key, float(rate_hz)), (latency_key, float(latency_ms / 1e3))],
                    swept: latency_ms,
                };
                match self {
                    // The paper's experiments' noise is white: a sensor's own correlation
                    // (the BioTac-like one's 50 ms) is not theirs.
                    Self::Exp1 => Level { noise: (step * 0.01, 0.0), sensing: white(), swept: step },
                    Self::Exp2 => Level { noise: (0.005, step), sensing: white(), swept: step },
                    Self::Correlation => Level {
                        noise: (0.005, 0.3),
                        sensing: vec![("correlation_time_s", float(TAUS_S[k - 1]))],
                        swept: TAUS_S[k - 1] * 1000.0,
                    },
                    Self::TactelPitch => sensed("tactel_pitch_m", float(step * 0.01), step * 10.0),
                    Self::Threshold => sensed("contact_threshold_n", float(step * 0.5), step * 0.5),
                    Self::Dropout => Level {
                        noise: (0.0, 0.0),
                        sensing: vec![
                            ("dropout_fraction", float(step * 0.1)),
                            ("dropout_burst_min_s", float(0.001)),
                            ("dropout_burst_max_s", float(0.02)),
                        ],
                        swept: step * 10.0,
                    },
                    Self::Latency => Level {
                        noise: (0.0, 0.0),
                        sensing: vec![
                            ("tactile_latency_s", float(0.002 * k as f64)),
                            ("pose_latency_s", float(0.002 * k as f64)),
                        ],
                        swept: (2 * k) as f64,
                    },
                    Self::TactileRate => sensed("tactile_rate_hz", float(TACTILE_HZ[k - 1]), TACTILE_HZ[k - 1]),
                    Self::TactileLatency => {
                        late("tactile_rate_hz", 100.0, "tactile_latency_s", TACTILE_LATENCY_MS[k - 1])
                    }
                    Self::PoseRate => sensed("pose_rate_hz", float(POSE_HZ[k - 1]), POSE_HZ[k - 1]),
                    Self::PoseLatency => late("pose_rate_hz", 30.0, "pose_latency_s", POSE_LATENCY_MS[k - 1]),
                    Self::PoseNoise => Level {
                        noise: (0.0, 0.0),
                        sensing: vec![
                            ("pose_position_sigma_m", float(step * 0.005)),
                            ("pose_orientation_sigma_rad", float(step * 0.05)),
                        ],
                        swept: step * 5.0,
                    },
                }
            })
            .collect()
    }

    /// The swept value of a level, as the x axis of its plots shows it.
    pub fn swept_value(self, level: &LevelStats) -> f64 {
        match (self, level.swept) {
            (_, Some(swept)) => swept,
            (Self::Exp2, None) => level.force_noise,
            (_, None) => level.pos_noise_m * 100.0,
        }
    }

    pub fn swept_label(self) -> &'static str {
        match self {
            Self::Exp1 => "contact position noise σ_p (cm), σ_f = 0",
            Self::Exp2 => "contact force noise σ_f (N), σ_p = 0.5 cm",
            Self::Correlation => "correlation time τ (ms), σ_p = 0.5 cm, σ_f = 0.3 N",
            Self::TactelPitch => "tactel pitch (mm)",
            Self::Threshold => "contact detection threshold (N)",
            Self::Dropout => "time lost to dropouts (%), bursts of 1–20 ms",
            Self::Latency => "latency of readings and pose (ms)",
            Self::PoseNoise => "pose noise σ (mm; ×0.01 rad)",
            Self::TactileRate => "tactile sample rate (Hz)",
            Self::TactileLatency => "tactile latency (ms), 100 Hz",
            Self::PoseRate => "pose sample rate (Hz)",
            Self::PoseLatency => "pose latency (ms), 30 Hz",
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
    /// The engine every episode runs on.
    pub sim: Engine,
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
    /// The engine (rapier unless `--sim` named another).
    #[serde(default = "rapier_name")]
    pub sim: String,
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

/// The settings of level `l`: the plan's, with the level's `[sensing]` keys in a config file of
/// its own (`DIR/configs/level-LL.toml`, the plan's file's keys and the level's).
fn level_settings(plan: &SweepPlan, l: usize, level: &Level) -> Result<Settings, LaunchError> {
    let settings = plan.episode_settings();
    if level.sensing.is_empty() {
        return Ok(settings);
    }
    let keys: Vec<(&str, &str, toml::Value)> =
        level.sensing.iter().map(|(key, value)| ("sensing", *key, value.clone())).collect();
    let file = plan.out.join("configs").join(format!("level-{:02}.toml", l + 1));
    let note = format!("inhand sweep --exp {}: level {}", plan.exp.name(), l + 1);
    crate::settings::write_config(settings.config.as_deref(), &keys, &file, &note)?;
    Ok(Settings { config: Some(file), ..settings })
}

/// The episodes of a plan, level by level.
pub fn launches(plan: &SweepPlan) -> Result<Vec<RunOptions>, LaunchError> {
    let tag = inhand_runtime::run::fresh_run_id();
    let mut launches = Vec::new();
    for (l, level) in plan.exp.levels().into_iter().enumerate() {
        let settings = level_settings(plan, l, &level)?;
        for r in 0..plan.runs {
            let seed = plan.first_seed + (l * plan.runs + r) as u64;
            let episode = settings.episode("cylinder", "translate-y", level.noise, seed);
            let out = plan.out.join(format!("level-{:02}", l + 1)).join(format!("run-{:02}", r + 1));
            let run_id = format!("{tag}{}l{l}r{r}", plan.exp.name());
            let run = batch_run(episode, out, run_id);
            launches.push(RunOptions { peer_timeout_ms: plan.peer_timeout_ms, sim: plan.sim, ..run });
        }
    }
    Ok(launches)
}

/// Runs the sweep and writes `sweep.json` and its plots into the plan's directory.
pub fn run(plan: &SweepPlan) -> Result<SweepReport, LaunchError> {
    Ok(run_batch(plan, Batch::All)?.expect("a whole sweep has a report"))
}

/// Runs the sweep, a part of it (`None`: the part's results are in its `shard.json`), or
/// reports on merged parts.
pub fn run_batch(plan: &SweepPlan, batch: Batch) -> Result<Option<SweepReport>, LaunchError> {
    let started = std::time::Instant::now();
    let launches = launches(plan)?;
    let Some(study) = run_study(&launches, plan.jobs, plan.exp.name(), batch, &plan.out)? else {
        return Ok(None);
    };
    let report = report_of(plan, &launches, &study.results, study.wall_s(started));
    write(&report, &plan.out)?;
    Ok(Some(report))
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
        .map(|((level, results), launches)| {
            let seeds: Vec<u64> = launches.iter().map(|l| l.episode.seed).collect();
            let stats = LevelStats::new(level.noise.0, level.noise.1, &seeds, results);
            let number = |v: &toml::Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
            let sensing: Vec<(String, f64)> =
                level.sensing.iter().filter_map(|(k, v)| Some((k.to_string(), number(v)?))).collect();
            LevelStats { swept: Some(level.swept), sensing, ..stats }
        })
        .collect();
    let (paper_rate, rate_all_runs) = stats::overall_rates(&levels);
    let settings = plan.episode_settings();
    SweepReport {
        exp: plan.exp,
        object: "cylinder".into(),
        motion: "translate-y".into(),
        preset: settings.preset.name().into(),
        config_file: settings.config.as_ref().map(|f| f.display().to_string()),
        reference: settings.reference.unwrap_or_default().name().into(),
        sim: plan.sim.name().into(),
        overall_success_rate: paper_rate.rate,
        paper_rate,
        rate_all_runs,
        episodes: results.len(),
        levels,
        wall_s,
    }
}

fn rapier_name() -> String {
    Engine::Rapier.name().into()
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
