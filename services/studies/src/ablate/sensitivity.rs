//! `inhand ablate --sensitivity`: does a result hang on a few per cent of one gain? Every
//! continuous key of the inhand preset's `[controller]` table (each number that is not zero:
//! zero scales to itself) at ×0.8 and ×1.2, the others at the preset's values, over the nine
//! default episodes (sphere, cylinder, box × translate-y, rotate-y, figure eight; seed 1), on
//! each engine, with ideal sensing and under `--sensor realistic`. An episode *holds* when it
//! succeeds with its maximum tracking error within the paper's bound (0.2); a change *flips* an
//! episode that holds, or fails, with the preset and does the other with the change.
//!
//! Each change is a config file in `DIR/configs/` (the key alone, over a base file if given),
//! so that any flip can be rerun by hand with `inhand run --config`.

use crate::settings::Settings;
use crate::shard::{Batch, run_study};
use inhand_frames::component::Engine;
use inhand_launcher::batch::EpisodeResult;
use inhand_launcher::launcher::{LaunchError, batch_run};
use inhand_model::config::{InhandConfig, SensorPreset};
use inhand_recorder::SUCCESS_ERROR_RATIO;
use inhand_runtime::RunOptions;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The factors every key is scaled by.
pub const FACTORS: [f64; 2] = [0.8, 1.2];
/// The nine default episodes' objects and motions, and their seed.
pub const OBJECTS: [&str; 3] = ["sphere", "cylinder", "box"];
pub const MOTIONS: [&str; 3] = ["translate-y", "rotate-y", "figure-eight"];
pub const SEED: u64 = 1;

/// What `inhand ablate --sensitivity` is asked to do.
#[derive(Debug, Clone)]
pub struct SensitivityPlan {
    pub out: PathBuf,
    pub jobs: usize,
    pub engines: Vec<Engine>,
    /// The keys to scale (default: every continuous key of the preset's controller).
    pub keys: Vec<String>,
    pub base_file: Option<PathBuf>,
}

/// The continuous keys of the inhand preset's `[controller]` table, in its order: the numbers
/// that are not zero (a switch, a name or a zero has no ×0.8).
pub fn continuous_keys() -> Vec<(String, f64)> {
    controller_table(&InhandConfig::default())
        .into_iter()
        .filter_map(|(key, value)| value.as_float().filter(|v| *v != 0.0).map(|v| (key, v)))
        .collect()
}

fn controller_table(config: &InhandConfig) -> toml::Table {
    let text = config.to_toml();
    let table: toml::Table = text.parse().expect("the preset prints as TOML");
    match table.get("controller") {
        Some(toml::Value::Table(t)) => t.clone(),
        _ => toml::Table::new(),
    }
}

/// One change: a key at a factor of its preset value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Change {
    pub key: String,
    pub factor: f64,
    pub value: f64,
    /// Why the change was not run (its value is outside the key's accepted range).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub refused: Option<String>,
}

impl Change {
    fn name(&self) -> String {
        format!("{}-x{}", self.key, self.factor)
    }
}

/// The conditions each change is run in: an engine and a sensor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Condition {
    pub engine: Engine,
    /// `None`: ideal sensing.
    pub sensor: Option<SensorPreset>,
}

impl Condition {
    pub fn name(&self) -> String {
        format!("{} {}", self.engine.name(), self.sensor.map_or("ideal", SensorPreset::name))
    }
}

/// One episode that a change flipped.
#[derive(Debug, Clone, Serialize)]
pub struct Flip {
    pub key: String,
    pub factor: f64,
    pub condition: String,
    pub object: String,
    pub motion: String,
    /// Whether it held with the preset, and the maximum tracking error with the preset and
    /// with the change (`null`: no error, the run failed as a run).
    pub held_before: bool,
    pub max_error_before: Option<f64>,
    pub max_error_after: Option<f64>,
    pub failure_after: Option<String>,
}

/// `sensitivity.json`.
#[derive(Debug, Clone, Serialize)]
pub struct SensitivityReport {
    pub seed: u64,
    pub factors: Vec<f64>,
    pub conditions: Vec<Condition>,
    /// Per condition, the nine episodes held with the preset.
    pub baseline_held: Vec<usize>,
    pub changes: Vec<Change>,
    pub flips: Vec<Flip>,
    pub runs: usize,
    pub wall_s: f64,
}

/// Whether an episode holds: success with the maximum tracking error within the bound.
fn holds(result: &EpisodeResult) -> bool {
    result.summary().is_some_and(|s| s.outcome.success && s.outcome.max_tracking_error_ratio <= SUCCESS_ERROR_RATIO)
}

fn max_error(result: &EpisodeResult) -> Option<f64> {
    result.summary().map(|s| s.outcome.max_tracking_error_ratio).filter(|e| e.is_finite())
}

/// The changes of the plan's keys, those outside their key's range marked refused.
pub fn changes(plan: &SensitivityPlan) -> Result<Vec<Change>, LaunchError> {
    let all = continuous_keys();
    let keys: Vec<(String, f64)> = if plan.keys.is_empty() {
        all
    } else {
        let names: Vec<&str> = all.iter().map(|(k, _)| k.as_str()).collect();
        plan.keys
            .iter()
            .map(|key| {
                all.iter().find(|(k, _)| k == key).cloned().ok_or_else(|| {
                    LaunchError::rule(format!("--keys {key}: not a continuous controller key ({})", names.join(", ")))
                })
            })
            .collect::<Result<_, _>>()?
    };
    let mut changes = Vec::new();
    for (key, preset) in keys {
        for factor in FACTORS {
            let value = preset * factor;
            let text = format!("[controller]\n{key} = {value:?}\n");
            let refused = InhandConfig::from_toml_str(&text, "sensitivity").err().map(|e| e.to_string());
            changes.push(Change { key: key.clone(), factor, value, refused });
        }
    }
    Ok(changes)
}

/// The conditions of the plan's engines, ideal and realistic each.
pub fn conditions(engines: &[Engine]) -> Vec<Condition> {
    engines
        .iter()
        .flat_map(|&engine| [None, Some(SensorPreset::Realistic)].map(|sensor| Condition { engine, sensor }))
        .collect()
}

fn config_path(out: &Path, change: &Change) -> PathBuf {
    out.join("configs").join(format!("{}.toml", change.name()))
}

/// The nine episodes of one condition under one config (None: the preset's).
fn nine(
    plan: &SensitivityPlan,
    condition: &Condition,
    config: Option<PathBuf>,
    dir: &str,
    tag: &str,
) -> Vec<RunOptions> {
    let settings = Settings { config, sensor: condition.sensor, ..Settings::default() };
    let mut launches = Vec::new();
    for object in OBJECTS {
        for motion in MOTIONS {
            let episode = settings.episode(object, motion, (0.0, 0.0), SEED);
            let sensor = condition.sensor.map_or("ideal", SensorPreset::name);
            let out = plan
                .out
                .join(dir)
                .join(format!("{}-{sensor}", condition.engine.name()))
                .join(format!("{object}-{motion}"));
            let run = batch_run(episode, out, format!("{tag}{}", launches.len()));
            launches.push(RunOptions { sim: condition.engine, ..run });
        }
    }
    launches
}

/// Runs the study (or a part of it, or reports merged parts); writes `sensitivity.json`,
/// `sensitivity.md` and `sensitivity.svg` into the plan's directory.
pub fn run(plan: &SensitivityPlan, batch: Batch) -> Result<Option<SensitivityReport>, LaunchError> {
    let started = std::time::Instant::now();
    let changes = changes(plan)?;
    let conditions = conditions(&plan.engines);
    let tag = inhand_runtime::run::fresh_run_id();
    // The preset's nine per condition first, then each change's, condition by condition.
    let mut launches = Vec::new();
    for (c, condition) in conditions.iter().enumerate() {
        launches.extend(nine(plan, condition, plan.base_file.clone(), "preset", &format!("{tag}p{c}e")));
    }
    let run_changes: Vec<&Change> = changes.iter().filter(|c| c.refused.is_none()).collect();
    for (k, change) in run_changes.iter().enumerate() {
        let file = config_path(&plan.out, change);
        let value = toml::Value::Float(change.value);
        let note = format!("inhand ablate --sensitivity: {} × {} over the inhand preset", change.key, change.factor);
        crate::settings::write_config(plan.base_file.as_deref(), &[("controller", &change.key, value)], &file, &note)?;
        for (c, condition) in conditions.iter().enumerate() {
            launches.extend(nine(plan, condition, Some(file.clone()), &change.name(), &format!("{tag}k{k}c{c}e")));
        }
    }
    let Some(study) = run_study(&launches, plan.jobs, "sensitivity", batch, &plan.out)? else {
        return Ok(None);
    };
    let episodes = OBJECTS.len() * MOTIONS.len();
    let per_config = episodes * conditions.len();
    let (preset, changed) = study.results.split_at(per_config);
    let baseline_held =
        preset.chunks(episodes).map(|nine| nine.iter().filter(|r| holds(r)).count()).collect::<Vec<_>>();
    let mut flips = Vec::new();
    for (change, results) in run_changes.iter().zip(changed.chunks(per_config)) {
        for (c, condition) in conditions.iter().enumerate() {
            for e in 0..episodes {
                let (before, after) = (&preset[c * episodes + e], &results[c * episodes + e]);
                let held_before = holds(before);
                if held_before != holds(after) {
                    flips.push(Flip {
                        key: change.key.clone(),
                        factor: change.factor,
                        condition: condition.name(),
                        object: OBJECTS[e / MOTIONS.len()].into(),
                        motion: MOTIONS[e % MOTIONS.len()].into(),
                        held_before,
                        max_error_before: max_error(before),
                        max_error_after: max_error(after),
                        failure_after: after.failure().map(|f| f.name().to_string()),
                    });
                }
            }
        }
    }
    let report = SensitivityReport {
        seed: SEED,
        factors: FACTORS.to_vec(),
        conditions,
        baseline_held,
        changes,
        flips,
        runs: launches.len(),
        wall_s: study.wall_s(started),
    };
    write(&report, &plan.out)?;
    Ok(Some(report))
}

fn write(report: &SensitivityReport, out: &Path) -> Result<(), LaunchError> {
    let fail = |file: &Path, e: String| LaunchError::Summary(format!("{}: {e}", file.display()));
    std::fs::create_dir_all(out).map_err(|e| fail(out, e.to_string()))?;
    let json = out.join("sensitivity.json");
    let text = serde_json::to_string_pretty(report).expect("the report serialises");
    std::fs::write(&json, text + "\n").map_err(|e| fail(&json, e.to_string()))?;
    let md = out.join("sensitivity.md");
    std::fs::write(&md, table(report)).map_err(|e| fail(&md, e.to_string()))?;
    let svg = out.join("sensitivity.svg");
    plot(report, &svg).map_err(|e| fail(&svg, e))
}

/// Flips of one change under one condition.
fn flips_of(report: &SensitivityReport, change: &Change, condition: &Condition) -> usize {
    let name = condition.name();
    report.flips.iter().filter(|f| f.key == change.key && f.factor == change.factor && f.condition == name).count()
}

/// A value as a table shows it: to six decimals, without trailing zeros (0.8 × 0.05 prints
/// as 0.04, not 0.04000000000000001).
fn short(value: f64) -> String {
    let text = format!("{value:.6}");
    text.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// `sensitivity.md`: the flips per change and condition, then every flip.
pub fn table(report: &SensitivityReport) -> String {
    let mut md = String::new();
    let names: Vec<String> = report.conditions.iter().map(Condition::name).collect();
    let _ = writeln!(
        md,
        "Each continuous key of the inhand preset's controller at ×0.8 and ×1.2, over the nine default \
         episodes (seed {}): how many episodes each change flipped (held ↔ not held; held: success and \
         maximum tracking error ≤ {SUCCESS_ERROR_RATIO}). With the preset: {}.\n",
        report.seed,
        names
            .iter()
            .zip(&report.baseline_held)
            .map(|(n, h)| format!("{n} {h}/{}", OBJECTS.len() * MOTIONS.len()))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(md, "| key | factor | value | {} |", names.join(" | "));
    let _ = writeln!(md, "|---|---|---|{}", "---|".repeat(names.len()));
    for change in &report.changes {
        let cells: Vec<String> = match &change.refused {
            Some(_) => names.iter().map(|_| "out of range".to_string()).collect(),
            None => report.conditions.iter().map(|c| flips_of(report, change, c).to_string()).collect(),
        };
        let _ =
            writeln!(md, "| `{}` | ×{} | {} | {} |", change.key, change.factor, short(change.value), cells.join(" | "));
    }
    let _ = writeln!(md, "\n{} flips in {} runs ({:.0} s):\n", report.flips.len(), report.runs, report.wall_s);
    if !report.flips.is_empty() {
        let _ = writeln!(md, "| key | factor | condition | episode | preset: max error | changed: max error |");
        let _ = writeln!(md, "|---|---|---|---|---|---|");
        let err = |e: Option<f64>| e.map_or("–".to_string(), |e| format!("{e:.3}"));
        for f in &report.flips {
            let after = match &f.failure_after {
                Some(failure) => format!("{} ({failure})", err(f.max_error_after)),
                None => err(f.max_error_after),
            };
            let _ = writeln!(
                md,
                "| `{}` | ×{} | {} | {} {} | {} | {after} |",
                f.key,
                f.factor,
                f.condition,
                f.object,
                f.motion,
                err(f.max_error_before)
            );
        }
    }
    md
}

/// `sensitivity.svg`: each change's flips, summed over the conditions, one bar per change.
fn plot(report: &SensitivityReport, path: &Path) -> Result<(), String> {
    use plotters::prelude::*;
    let fail = |e: &dyn std::fmt::Display| e.to_string();
    inhand_recorder::use_embedded_font();
    let changes: Vec<&Change> = report.changes.iter().filter(|c| c.refused.is_none()).collect();
    let counts: Vec<usize> =
        changes.iter().map(|c| report.conditions.iter().map(|k| flips_of(report, c, k)).sum()).collect();
    let top = counts.iter().copied().max().unwrap_or(0).max(1) as f64 + 0.5;
    let height = 120 + 16 * changes.len() as u32;
    let root = SVGBackend::new(path, (900, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption("episodes flipped by each key at ×0.8 and ×1.2 (all conditions)", ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(280)
        .build_cartesian_2d(0.0..top, 0.0..changes.len().max(1) as f64)
        .map_err(|e| fail(&e))?;
    let labels: Vec<String> = changes.iter().map(|c| format!("{} ×{}", c.key, c.factor)).collect();
    chart
        .configure_mesh()
        .disable_y_mesh()
        .x_desc("episodes flipped")
        .y_labels(changes.len().max(1))
        .y_label_formatter(&|y| labels.get(*y as usize).cloned().unwrap_or_default())
        .draw()
        .map_err(|e| fail(&e))?;
    let bars = counts.iter().enumerate().map(|(i, &n)| {
        let colour = if n == 0 { RGBColor(150, 190, 150) } else { RGBColor(210, 80, 60) };
        Rectangle::new([(0.0, i as f64 + 0.15), (n as f64, i as f64 + 0.85)], colour.filled())
    });
    chart.draw_series(bars).map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_keys_are_the_presets_nonzero_numbers_and_out_of_range_changes_are_refused() {
        let keys = continuous_keys();
        let names: Vec<&str> = keys.iter().map(|(k, _)| k.as_str()).collect();
        assert!(names.contains(&"kp_position") && names.contains(&"null_space_rate_rad_s"), "{names:?}");
        // Switches and zeros have no ×0.8.
        assert!(!names.contains(&"accumulate_targets") && !names.contains(&"force_branch_from"));
        assert!(keys.iter().all(|(_, v)| *v != 0.0));
        let plan = SensitivityPlan {
            out: PathBuf::from("unused"),
            jobs: 1,
            engines: vec![Engine::Rapier],
            keys: vec!["offset_kp_position".into()],
            base_file: None,
        };
        let changes = changes(&plan).unwrap();
        // 1.0 × 1.2 is past the key's range 0–1; 0.8 is within it.
        assert_eq!(changes.len(), 2);
        assert!(changes[0].refused.is_none(), "{changes:?}");
        assert!(changes[1].refused.as_deref().is_some_and(|e| e.contains("offset_kp_position")), "{changes:?}");
        let unknown = SensitivityPlan { keys: vec!["grip".into()], ..plan };
        assert!(changes_err(&unknown).contains("--keys grip"));
    }

    fn changes_err(plan: &SensitivityPlan) -> String {
        changes(plan).err().map(|e| e.to_string()).unwrap_or_default()
    }
}
