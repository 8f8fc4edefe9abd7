//! Where the paper's planner works: the cylinder's translate-y (step, no noise) over the
//! contact friction μ × the cylinder's length, which sets how far the fingers spread along
//! it (the pre-grasp spreads them by 0.8 × the half length, 22 … 34 mm). Each cell is run with
//! the paper's and with inhand's controller; beside its outcome, the geometry that explains
//! it: the angle between each planned force direction and the contact's inward normal,
//! against the friction cone's half-angle atan μ.
//!
//! The angles are recomputed from the episode log with the planner itself (`plan_forces` on
//! the recorded sensed contact locations and the preset's blend): exact for the paper's
//! controller, which plans from the raw readings; for inhand's, which plans from filtered
//! ones, the unfiltered approximation (noise-free, the two differ little).

use crate::settings::Settings;
use inhand_controller::plan_forces;
use inhand_frames::{FINGERS, Phase};
use inhand_launcher::bad_input::BadInput;
use inhand_launcher::batch::{EpisodeResult, run_all};
use inhand_launcher::launcher::{LaunchError, batch_run};
use inhand_model::config::{Preset, Reference};
use inhand_model::hand::palm_in_world;
use inhand_model::object::PRESET_MASS_KG;
use inhand_model::scenario::FINGER_FRICTION;
use inhand_recorder::read_log;
use inhand_runtime::RunOptions;
use nalgebra::{Point3, Vector3};
use serde::Serialize;
use std::path::Path;

/// The contact friction coefficients of the map's columns.
pub const FRICTIONS: [f64; 6] = [0.3, 0.5, 0.7, 1.0, 1.4, 2.0];
/// The cylinder lengths of its rows (the preset's: 9 cm), metres; the fingers' spread along
/// the object is 0.8 × half of it, within 22 … 34 mm.
pub const LENGTHS_M: [f64; 5] = [0.055, 0.065, 0.075, 0.085, 0.09];
/// The preset cylinder's radius.
const RADIUS_M: f64 = 0.014;
/// The angles are taken from this long before the release to this long after it.
const ANGLE_WINDOW_S: (f64, f64) = (0.1, 0.1);

/// One cell of the map, for one controller.
#[derive(Debug, Clone, Serialize)]
pub struct MapCell {
    pub preset: String,
    pub friction: f64,
    pub length_m: f64,
    pub spread_m: f64,
    pub success: bool,
    /// `null`, a failure class, or `inaccurate` (the final error above 0.2).
    pub outcome: String,
    pub final_error_ratio: Option<f64>,
    /// The friction cone's half-angle, atan of the contact's μ (rapier takes the smaller of
    /// the object's and the finger's), degrees.
    pub cone_half_angle_deg: f64,
    /// Per finger (thumb, first, middle, ring): the median angle between the planned force
    /// direction and the inward contact normal around the release, degrees.
    pub force_normal_angle_deg: Option<[f64; FINGERS]>,
    /// The largest of them.
    pub worst_angle_deg: Option<f64>,
}

/// `map.json`.
#[derive(Debug, Clone, Serialize)]
pub struct FrictionMap {
    pub frictions: Vec<f64>,
    pub lengths_m: Vec<f64>,
    pub cells: Vec<MapCell>,
    pub wall_s: f64,
}

fn spread_m(length_m: f64) -> f64 {
    (0.8 * length_m / 2.0).clamp(inhand_model::hand::MIN_SPREAD_M, inhand_model::hand::MAX_SPREAD_M)
}

/// Runs the map's episodes for both presets; `base_file` (if any) is every episode's config.
pub fn run(out: &Path, jobs: usize, base_file: Option<&Path>) -> Result<FrictionMap, LaunchError> {
    let started = std::time::Instant::now();
    let fail = |file: &Path, e: String| LaunchError::BadInput(BadInput::input(format!("{}", file.display()), e));
    let objects = out.join("objects");
    std::fs::create_dir_all(&objects).map_err(|e| fail(&objects, e.to_string()))?;
    let tag = inhand_runtime::run::fresh_run_id();
    let mut cells = Vec::new();
    let mut launches: Vec<RunOptions> = Vec::new();
    for preset in [Preset::Paper, Preset::Inhand] {
        let settings = Settings {
            preset,
            config: base_file.map(Path::to_path_buf),
            reference: Some(Reference::Step),
            ..Settings::default()
        };
        for &length in &LENGTHS_M {
            for &friction in &FRICTIONS {
                let name = format!("cylinder-l{:.0}mm-mu{friction}", length * 1000.0);
                let object = objects.join(format!("{name}.toml"));
                let text = format!(
                    "shape = \"cylinder\"\nradius_m = {RADIUS_M}\nheight_m = {length}\nmass_kg = {PRESET_MASS_KG}\nfriction = {friction}\n"
                );
                std::fs::write(&object, text).map_err(|e| fail(&object, e.to_string()))?;
                let episode = settings.episode(&object.display().to_string(), "translate-y", (0.0, 0.0), 1);
                let dir = out.join(preset.name()).join(&name);
                launches.push(batch_run(episode, dir, format!("{tag}m{}", launches.len())));
                let contact_mu = friction.min(FINGER_FRICTION);
                cells.push(MapCell {
                    preset: preset.name().into(),
                    friction,
                    length_m: length,
                    spread_m: spread_m(length),
                    success: false,
                    outcome: String::new(),
                    final_error_ratio: None,
                    cone_half_angle_deg: contact_mu.atan().to_degrees(),
                    force_normal_angle_deg: None,
                    worst_angle_deg: None,
                });
            }
        }
    }
    let results = run_all(&launches, jobs, "friction map")?;
    for ((cell, launch), result) in cells.iter_mut().zip(&launches).zip(&results) {
        fill(cell, launch, result);
    }
    let map = FrictionMap {
        frictions: FRICTIONS.to_vec(),
        lengths_m: LENGTHS_M.to_vec(),
        cells,
        wall_s: started.elapsed().as_secs_f64(),
    };
    let json = out.join("map.json");
    std::fs::write(&json, serde_json::to_string_pretty(&map).expect("the map serialises") + "\n")
        .map_err(|e| fail(&json, e.to_string()))?;
    Ok(map)
}

fn fill(cell: &mut MapCell, launch: &RunOptions, result: &EpisodeResult) {
    cell.success = result.success();
    cell.outcome = match (result.failure(), result.success()) {
        (Some(failure), _) => {
            serde_json::to_value(failure).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default()
        }
        (None, true) => "success".into(),
        (None, false) => "inaccurate".into(),
    };
    cell.final_error_ratio = result.summary().map(|s| s.outcome.final_error_ratio).filter(|e| e.is_finite());
    let blend = launch.episode.resolve().map_or(0.0, |e| e.config.controller.opposition_blend);
    if let Some(angles) = angles(&launch.out_dir().join("episode.log"), blend) {
        cell.worst_angle_deg = Some(angles.iter().copied().fold(0.0, f64::max));
        cell.force_normal_angle_deg = Some(angles);
    }
}

/// Per finger, the median angle (degrees) between the planned force direction and the
/// inward contact normal, over the cycles around the release with all four in contact.
pub fn angles(log: &Path, opposition_blend: f64) -> Option<[f64; FINGERS]> {
    let log = read_log(log).ok()?;
    let release = log.records.iter().position(|r| r.truth.header.phase() == Some(Phase::Stabilise))?;
    let step_s = 1e-9 * (log.records.get(1)?.truth.header.sim_time_ns - log.records[0].truth.header.sim_time_ns) as f64;
    let (before, after) = ((ANGLE_WINDOW_S.0 / step_s) as usize, (ANGLE_WINDOW_S.1 / step_s) as usize);
    let to_palm = palm_in_world().rotation.inverse();
    let mut per_finger: [Vec<f64>; FINGERS] = Default::default();
    for record in log.records.iter().skip(release.saturating_sub(before)).take(before + after) {
        let sensed = &record.sensed.fingertips;
        if !sensed.iter().all(|c| c.touching()) || !record.truth.contacts.iter().all(|c| c.in_contact != 0) {
            continue;
        }
        let points: [Point3<f64>; FINGERS] = std::array::from_fn(|i| Point3::from(sensed[i].location_palm_m));
        let Ok(plan) = plan_forces(&points, &[true; FINGERS], 1.0, opposition_blend) else { continue };
        for (i, angles) in per_finger.iter_mut().enumerate() {
            let inward = -(to_palm * Vector3::from(record.truth.contacts[i].normal_world));
            angles.push(plan.directions[i].angle(&inward).to_degrees());
        }
    }
    let mut medians = [0.0; FINGERS];
    for (i, angles) in per_finger.iter_mut().enumerate() {
        if angles.is_empty() {
            return None;
        }
        angles.sort_by(f64::total_cmp);
        medians[i] = angles[angles.len() / 2];
    }
    Some(medians)
}

/// The map as Markdown: one table per controller, a cell per (length, μ).
pub fn markdown(map: &FrictionMap) -> String {
    use std::fmt::Write as _;
    let mut md = String::new();
    for preset in [Preset::Paper, Preset::Inhand] {
        let _ = writeln!(
            md,
            "\n{} controller (cell: outcome, worst finger's median force–normal angle / cone half-angle):\n",
            preset.name()
        );
        let header: Vec<String> = map.frictions.iter().map(|mu| format!("μ {mu}")).collect();
        let _ = writeln!(md, "| length (spread) | {} |", header.join(" | "));
        let _ = writeln!(md, "|---|{}", "---|".repeat(map.frictions.len()));
        for &length in &map.lengths_m {
            let row: Vec<String> = map
                .cells
                .iter()
                .filter(|c| c.preset == preset.name() && c.length_m == length)
                .map(|c| {
                    let angle = c.worst_angle_deg.map_or_else(|| "–".into(), |a| format!("{a:.0}°"));
                    format!("{} {angle}/{:.0}°", c.outcome.replace('_', " "), c.cone_half_angle_deg)
                })
                .collect();
            let _ = writeln!(
                md,
                "| {:.1} cm ({:.0} mm) | {} |",
                length * 100.0,
                spread_m(length) * 1000.0,
                row.join(" | ")
            );
        }
    }
    md
}
