//! `inhand ablate`: the paper's Exp1 and Exp2 for the paper's controller, for the paper's
//! controller with each of inhand's changes alone, and for inhand's controller, all with the
//! paper's step reference; a table of both success rates with intervals and the failure
//! classes beside the paper's, and a forest plot of the rates.
//!
//! Each variant is the paper preset plus one key (or the inhand preset), written as a config
//! file into `DIR/configs/`, so that any row can be rerun by hand with `inhand sweep`.

pub mod factorial;
pub mod map;
pub mod mechanism;
mod plot;
pub mod sensitivity;

use crate::paper::{self, paper_rate};
use crate::settings::Settings;
use crate::shard::{Batch, run_study};
use crate::sweep::stats::{FailureCounts, LevelStats, Rate, overall_rates};
use crate::sweep::{Experiment, SweepPlan, SweepReport};
use inhand_launcher::bad_input::BadInput;
use inhand_launcher::launcher::LaunchError;
use inhand_model::config::{Preset, Reference};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One controller of the ablation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Variant {
    /// The row's name, also its directory's.
    pub name: &'static str,
    pub preset: Preset,
    /// The one key set over the preset (`table.key`, TOML value), if any.
    pub key: Option<(&'static str, &'static str, &'static str)>,
    pub what: &'static str,
    /// Run by default (the leave-one-out rows only when named).
    pub default: bool,
}

/// Every variant, in the table's order: the default rows, then inhand's controller with one
/// change taken back (run when named in `--variants`).
pub const VARIANTS: [Variant; 12] = [
    Variant {
        name: "paper",
        preset: Preset::Paper,
        key: None,
        what: "the paper's controller (eq. 1–6, raw readings)",
        default: true,
    },
    Variant {
        name: "paper+opposition-blend",
        preset: Preset::Paper,
        key: Some(("controller", "opposition_blend", "0.9")),
        what: "force directions blended 0.9 towards the opposition axis",
        default: true,
    },
    Variant {
        name: "paper+spacing-guard",
        preset: Preset::Paper,
        key: Some(("controller", "min_fingertip_distance_m", "0.023")),
        what: "no fingertip stepped towards a neighbour closer than 2.3 cm",
        default: true,
    },
    Variant {
        name: "paper+contact-filter",
        preset: Preset::Paper,
        key: Some(("controller", "contact_filter_s", "0.1")),
        what: "contact locations low-passed (0.1 s) in the object frame",
        default: true,
    },
    Variant {
        name: "paper+force-filter",
        preset: Preset::Paper,
        key: Some(("controller", "force_filter_s", "0.005")),
        what: "force readings low-passed (5 ms)",
        default: true,
    },
    Variant {
        name: "paper+adaptive-grip",
        preset: Preset::Paper,
        key: Some(("controller", "grip_rise_n_per_s", "50.0")),
        what: "the grip raised where a contact slides (the load-adaptive grip)",
        default: true,
    },
    Variant {
        name: "inhand",
        preset: Preset::Inhand,
        key: None,
        what: "inhand's controller: all five changes",
        default: true,
    },
    Variant {
        name: "inhand-opposition-blend",
        preset: Preset::Inhand,
        key: Some(("controller", "opposition_blend", "0.0")),
        what: "inhand's controller with the paper's centroid directions",
        default: false,
    },
    Variant {
        name: "inhand-spacing-guard",
        preset: Preset::Inhand,
        key: Some(("controller", "min_fingertip_distance_m", "0.0")),
        what: "inhand's controller without the spacing guard",
        default: false,
    },
    Variant {
        name: "inhand-contact-filter",
        preset: Preset::Inhand,
        key: Some(("controller", "contact_filter_s", "0.0")),
        what: "inhand's controller with raw contact locations",
        default: false,
    },
    Variant {
        name: "inhand-force-filter",
        preset: Preset::Inhand,
        key: Some(("controller", "force_filter_s", "0.0")),
        what: "inhand's controller with raw force readings",
        default: false,
    },
    Variant {
        name: "inhand-adaptive-grip",
        preset: Preset::Inhand,
        key: Some(("controller", "grip_rise_n_per_s", "0.0")),
        what: "inhand's controller with the paper's fixed grip",
        default: false,
    },
];

pub fn variant(name: &str) -> Option<Variant> {
    VARIANTS.into_iter().find(|v| v.name == name)
}

/// What `inhand ablate` is asked to do.
#[derive(Debug, Clone)]
pub struct AblationPlan {
    pub out: PathBuf,
    pub runs: usize,
    pub jobs: usize,
    pub variants: Vec<Variant>,
    /// A file every variant's key is set over (e.g. other timing), if any.
    pub base_file: Option<PathBuf>,
    /// Also run the friction × spread map.
    pub map: bool,
}

/// One row: a variant's two sweeps pooled.
#[derive(Debug, Clone, Serialize)]
pub struct AblationRow {
    pub variant: String,
    pub preset: String,
    /// The key set over the preset, `table.key = value`.
    pub change: Option<String>,
    pub config_file: String,
    pub episodes: usize,
    pub successes: usize,
    /// successes / (runs − grasp failures), the paper's rate.
    pub paper_rate: Rate,
    pub rate_all_runs: Rate,
    pub failures: FailureCounts,
    pub inaccurate: usize,
    pub episodes_with_contacts_lost: usize,
    /// Mean final error ratio of the runs that held the object (no failure class).
    pub held_final_error_mean: Option<f64>,
    pub exp1: SweepReport,
    pub exp2: SweepReport,
}

/// `ablation.json`.
#[derive(Debug, Clone, Serialize)]
pub struct AblationReport {
    pub reference: String,
    pub runs_per_level: usize,
    pub rows: Vec<AblationRow>,
    /// The paper's own counts (200 runs): 19 grasp failures, 22 collisions, 1 surface change.
    pub paper: Rate,
    /// Where the paper's planner works (`map/map.json`), if it was run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub map: Option<map::FrictionMap>,
    pub wall_s: f64,
}

/// Writes the variant's config file: the base file's keys, then the variant's one key.
fn config_file(plan: &AblationPlan, variant: &Variant) -> Result<PathBuf, LaunchError> {
    let keys: Vec<(&str, &str, toml::Value)> = variant
        .key
        .map(|(section, key, value)| (section, key, value.parse().expect("the variants' values are TOML")))
        .into_iter()
        .collect();
    let file = plan.out.join("configs").join(format!("{}.toml", variant.name));
    let note = format!("inhand ablate: {} over the {} preset", variant.what, variant.preset.name());
    crate::settings::write_config(plan.base_file.as_deref(), &keys, &file, &note)?;
    Ok(file)
}

/// The two sweeps of each variant, as plans.
fn plans(plan: &AblationPlan) -> Result<Vec<(Variant, [SweepPlan; 2])>, LaunchError> {
    let mut plans = Vec::new();
    for variant in &plan.variants {
        let settings = Settings {
            preset: variant.preset,
            config: Some(config_file(plan, variant)?),
            reference: Some(Reference::Step),
            ..Settings::default()
        };
        settings.resolve().map_err(|e| LaunchError::from(BadInput::cause(e)))?;
        let sweep = |exp: Experiment| SweepPlan {
            exp,
            runs: plan.runs,
            jobs: plan.jobs,
            out: plan.out.join(variant.name).join(exp.name()),
            first_seed: 1,
            settings: settings.clone(),
            peer_timeout_ms: inhand_launcher::launcher::BATCH_PEER_TIMEOUT_MS,
            keep_logs: false,
            sim: inhand_runtime::Engine::Rapier,
        };
        plans.push((*variant, [sweep(Experiment::Exp1), sweep(Experiment::Exp2)]));
    }
    Ok(plans)
}

/// Runs every variant's sweeps as one batch under one progress bar; writes `ablation.json`,
/// `ablation.md`, `ablation.svg` and each sweep's own outputs.
pub fn run(plan: &AblationPlan, batch: Batch) -> Result<Option<AblationReport>, LaunchError> {
    if plan.map && !matches!(batch, Batch::All) {
        return Err(LaunchError::rule(
            "--shard: the friction map is not sharded; run the shards with --no-map (and the map alone)",
        ));
    }
    let started = std::time::Instant::now();
    let plans = plans(plan)?;
    let mut launches = Vec::new();
    for (_, sweeps) in &plans {
        for sweep in sweeps {
            launches.push(crate::sweep::launches(sweep)?);
        }
    }
    let all: Vec<_> = launches.iter().flatten().cloned().collect();
    let Some(study) = run_study(&all, plan.jobs, "ablation", batch, &plan.out)? else {
        return Ok(None);
    };
    let (results, wall_s) = (&study.results, || study.wall_s(started));
    let mut rows = Vec::new();
    let mut offset = 0;
    let mut sweeps_done = launches.iter();
    for (variant, sweeps) in &plans {
        let mut reports = Vec::new();
        for sweep in sweeps {
            let these = sweeps_done.next().expect("one launch list per sweep");
            let results = &results[offset..offset + these.len()];
            offset += these.len();
            let report = crate::sweep::report_of(sweep, these, results, wall_s());
            crate::sweep::write(&report, &sweep.out)?;
            reports.push(report);
        }
        let [exp1, exp2]: [SweepReport; 2] = reports.try_into().expect("two sweeps");
        rows.push(row(variant, &sweeps[0].settings, exp1, exp2));
    }
    let map = match plan.map {
        true => {
            let dir = plan.out.join("map");
            let map = map::run(&dir, plan.jobs, plan.base_file.as_deref())?;
            let svg = dir.join("map.svg");
            plot::map(&map, &svg).map_err(|e| LaunchError::BadInput(BadInput::input(svg.display().to_string(), e)))?;
            Some(map)
        }
        false => None,
    };
    let report = AblationReport {
        reference: Reference::Step.name().into(),
        runs_per_level: plan.runs,
        rows,
        paper: paper_rate(),
        map,
        wall_s: wall_s(),
    };
    write(&report, &plan.out)?;
    Ok(Some(report))
}

fn row(variant: &Variant, settings: &Settings, exp1: SweepReport, exp2: SweepReport) -> AblationRow {
    let levels: Vec<&LevelStats> = exp1.levels.iter().chain(&exp2.levels).collect();
    let (paper_rate, rate_all_runs) = overall_rates(levels.iter().copied());
    let failures = FailureCounts::over(levels.iter().copied());
    // Each level's mean weighted by its runs.
    let held: usize = levels.iter().map(|l| l.held).sum();
    let weighted: f64 = levels.iter().filter_map(|l| l.held_final_error_mean.map(|m| m * l.held as f64)).sum();
    AblationRow {
        variant: variant.name.into(),
        preset: variant.preset.name().into(),
        change: variant.key.map(|(section, key, value)| format!("{section}.{key} = {value}")),
        config_file: settings.config.as_ref().map(|f| f.display().to_string()).unwrap_or_default(),
        episodes: exp1.episodes + exp2.episodes,
        successes: paper_rate.successes,
        paper_rate,
        rate_all_runs,
        inaccurate: levels.iter().map(|l| l.inaccurate).sum(),
        episodes_with_contacts_lost: levels.iter().map(|l| l.episodes_with_contacts_lost).sum(),
        failures,
        held_final_error_mean: (held > 0).then(|| weighted / held as f64),
        exp1,
        exp2,
    }
}

/// Writes `ablation.json`, `ablation.md` and `ablation.svg`.
pub fn write(report: &AblationReport, dir: &Path) -> Result<(), LaunchError> {
    let fail = |file: &Path, e: String| LaunchError::Summary(format!("{}: {e}", file.display()));
    let json = dir.join("ablation.json");
    let text = serde_json::to_string_pretty(report).expect("the report serialises");
    std::fs::write(&json, text + "\n").map_err(|e| fail(&json, e.to_string()))?;
    let page = dir.join("ablation.md");
    std::fs::write(&page, markdown(report)).map_err(|e| fail(&page, e.to_string()))?;
    let svg = dir.join("ablation.svg");
    plot::forest(report, &svg).map_err(|e| fail(&svg, e))
}

/// The table, one row per variant and the paper's last.
pub fn table(report: &AblationReport) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "| controller | changes over the paper's | paper's rate [95 %] | rate over all runs [95 %] | grasp | collision | surface | lost | other | error > 0.2 | contacts lost | mean final error (held) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for row in &report.rows {
        let f = &row.failures;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            row.variant,
            row.change.as_deref().map_or_else(
                || if row.preset == "paper" { "none".to_string() } else { "all five".to_string() },
                |c| if row.preset == "paper" { c.to_string() } else { format!("all five, but {c}") },
            ),
            row.paper_rate.display(),
            row.rate_all_runs.display(),
            f.grasp,
            f.finger_collision,
            f.surface_change,
            f.object_lost,
            f.timeout + f.component_died,
            row.inaccurate,
            row.episodes_with_contacts_lost,
            row.held_final_error_mean.map_or_else(|| "-".into(), |e| format!("{e:.3}")),
        );
    }
    let _ = writeln!(
        md,
        "| the paper (Vortex, its own runs) | | {} | {} | {} | {} | {} | – | – | – | – | below 0.2 |",
        report.paper.display(),
        Rate::new(report.paper.successes, 200).display(),
        paper::GRASP_FAILURES,
        paper::FINGER_COLLISIONS,
        paper::SURFACE_CHANGES,
    );
    md
}

fn markdown(report: &AblationReport) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# inhand ablate: the paper's controller and each of inhand's changes alone\n");
    let _ = writeln!(
        md,
        "Exp1 (σ_f = 0, σ_p = 0.1 … 1.0 cm) and Exp2 (σ_p = 0.5 cm, σ_f = 0.1 … 1.0 N), {} runs per level, the cylinder's 0.5 cm {} along y; every row the same episodes (seeds 1 …) on rapier. Rates with 95 % Wilson intervals; \"other\" is timeouts and dead components; \"contacts lost\" counts the episodes in which a fingertip lost its contact for good. {:.0} s.\n",
        report.runs_per_level, report.reference, report.wall_s
    );
    md.push_str(&table(report));
    let _ = writeln!(
        md,
        "\nThe paper's row is its own: Vortex, its hand, its gains, its noise as it describes it; only the counts and the rate formula are the same.\n\n![success rates](ablation.svg)"
    );
    if let Some(map) = &report.map {
        let _ = writeln!(
            md,
            "\n## Where the paper's planner works\n\nThe cylinder's translate-y step without noise over the contact friction μ and the cylinder's length (the fingers spread along it by 0.8 × its half length, 22 … 34 mm). An angle above the cone's half-angle atan μ is a planned force the contact cannot take without sliding. {:.0} s.",
            map.wall_s
        );
        md.push_str(&map::markdown(map));
        let _ = writeln!(md, "\n![friction map](map/map.svg)");
    }
    md
}
