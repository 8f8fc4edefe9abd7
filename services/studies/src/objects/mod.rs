//! `inhand bench objects`: how far the controller generalises, measured the way manipulation
//! benchmarks do: over objects drawn at random from a documented distribution, each run as
//! an ordinary `inhand run` episode (its object a file in `DIR/objects/`).
//!
//! The distribution (seeded, so `--seed` gives the same objects on any machine):
//! - shape: sphere, cylinder, box or capsule, equally likely;
//! - thickness along the grasp axis 28–50 mm (what the pre-grasp reaches), uniform: a
//!   cylinder's or capsule's diameter, a box's y extent; a box's x extent 28–60 mm; a
//!   sphere's diameter 40–50 mm, since a sphere is as long as it is thick and the three
//!   fingers spread at least 22 mm apart along the object's axis (on smaller spheres their
//!   tips meet: 11 of 21 spheres 28–40 mm across were held, measured);
//!   lengths along the object's axis: cylinder 60–120 mm, capsule's cylindrical part
//!   40–100 mm, box 60–150 mm;
//! - mass 10–300 g, log-uniform; friction 0.3–1.2, uniform;
//! - motion: translate-y, rotate-y or figure-eight, equally likely; the paper's noise
//!   (σ_p 5 mm, σ_f 0.3 N) on half of the objects.

mod plot;
use crate::settings::Settings;
use crate::shard::{Batch, run_study};
use crate::sweep::stats::{FailureCounts, Rate, median};
use inhand_launcher::bad_input::BadInput;
use inhand_launcher::batch::EpisodeResult;
use inhand_launcher::launcher::{LaunchError, batch_run};
use inhand_model::object::{ObjectSpec, Shape};
use inhand_model::scenario::Scenario;
use inhand_model::task::Task;
use inhand_recorder::Failure;
use inhand_runtime::{Engine, RunOptions};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

const SHAPES: [&str; 4] = ["sphere", "cylinder", "box", "capsule"];
const MOTIONS: [&str; 3] = ["translate-y", "rotate-y", "figure-eight"];
/// Bands of the rates.
pub const MASS_BANDS_KG: [(f64, f64); 3] = [(0.01, 0.05), (0.05, 0.15), (0.15, 0.3)];
pub const FRICTION_BANDS: [(f64, f64); 3] = [(0.3, 0.4), (0.4, 0.8), (0.8, 1.2)];
/// The acceptance set: objects with at least this friction.
pub const GRIPPABLE_FRICTION: f64 = 0.4;

/// One drawn object and what it is asked to do.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Draw {
    pub index: usize,
    pub shape: String,
    /// The shape's dimensions as in its object file (radius_m, height_m or size_m).
    pub dimensions_m: Vec<f64>,
    pub mass_kg: f64,
    pub friction: f64,
    pub motion: String,
    pub noisy: bool,
}

impl Draw {
    pub fn spec(&self) -> ObjectSpec {
        let d = &self.dimensions_m;
        let shape = match self.shape.as_str() {
            "sphere" => Shape::Sphere { radius_m: d[0] },
            "cylinder" => Shape::Cylinder { radius_m: d[0], height_m: d[1] },
            "capsule" => Shape::Capsule { radius_m: d[0], height_m: d[1] },
            _ => Shape::Box { size_m: [d[0], d[1], d[2]] },
        };
        ObjectSpec { name: format!("object-{:03}", self.index), shape, mass_kg: self.mass_kg, friction: self.friction }
    }

    /// The object file: the shape's keys as the object file names them, mass and friction.
    pub fn toml(&self) -> String {
        format!("# inhand bench objects: object {}\n{}", self.index, self.spec().to_toml())
    }
}

/// The ranges of the distribution's continuous draws: what `inhand draw-object` (the
/// Gymnasium environment's `randomize`) may narrow or widen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ranges {
    /// Log-uniform.
    pub mass_kg: (f64, f64),
    pub friction: (f64, f64),
    /// Across the grasp axis: a cylinder's or capsule's diameter, a box's y extent; a sphere's
    /// diameter within it but never below 40 mm (smaller spheres are not held).
    pub thickness_m: (f64, f64),
}

impl Default for Ranges {
    fn default() -> Self {
        Self { mass_kg: (0.01, 0.3), friction: (0.3, 1.2), thickness_m: (0.028, 0.05) }
    }
}

impl Ranges {
    /// What the draws may be: masses 1 g–2 kg, friction 0.05–2, thickness 20–60 mm (what the
    /// pre-grasp reaches), each range low ≤ high.
    pub fn check(&self) -> Result<(), String> {
        let within = |name: &str, (lo, hi): (f64, f64), (min, max): (f64, f64)| {
            if lo.is_finite() && hi.is_finite() && min <= lo && lo <= hi && hi <= max {
                Ok(())
            } else {
                Err(format!("{name} {lo},{hi}: a range LOW,HIGH within {min}–{max}, LOW ≤ HIGH"))
            }
        };
        within("mass_kg", self.mass_kg, (0.001, 2.0))?;
        within("friction", self.friction, (0.05, 2.0))?;
        within("thickness_m", self.thickness_m, (0.02, 0.06))
    }
}

/// A uniform draw from `lo..hi` (`lo` when the range is one value, with a draw still taken so
/// that the draws after it do not shift).
fn uniform(rng: &mut StdRng, lo: f64, hi: f64) -> f64 {
    if hi > lo {
        rng.random_range(lo..hi)
    } else {
        let _: f64 = rng.random();
        lo
    }
}

/// `n` objects of the distribution, from `seed`.
pub fn draw(n: usize, seed: u64) -> Vec<Draw> {
    draw_within(n, seed, &Ranges::default())
}

/// `n` objects of the distribution with `ranges`, from `seed`.
pub fn draw_within(n: usize, seed: u64, ranges: &Ranges) -> Vec<Draw> {
    let mut rng = StdRng::seed_from_u64(seed);
    let (thin, thick) = ranges.thickness_m;
    (0..n)
        .map(|index| {
            let shape = SHAPES[rng.random_range(0..SHAPES.len())];
            let half_width = uniform(&mut rng, thin / 2.0, thick / 2.0);
            let dimensions_m = match shape {
                "sphere" => vec![uniform(&mut rng, thin.max(0.04) / 2.0, thick.max(0.04) / 2.0)],
                "cylinder" => vec![half_width, rng.random_range(0.06..0.12)],
                "capsule" => vec![half_width, rng.random_range(0.04..0.10)],
                _ => vec![rng.random_range(0.028..0.06), 2.0 * half_width, rng.random_range(0.06..0.15)],
            };
            let (light, heavy) = ranges.mass_kg;
            let mass_kg = uniform(&mut rng, light.ln(), heavy.ln()).exp();
            let friction = uniform(&mut rng, ranges.friction.0, ranges.friction.1);
            let motion = MOTIONS[rng.random_range(0..MOTIONS.len())].to_string();
            let noisy = rng.random_bool(0.5);
            Draw { index, shape: shape.into(), dimensions_m, mass_kg, friction, motion, noisy }
        })
        .collect()
}

/// What `inhand bench objects` is asked to do.
#[derive(Debug, Clone)]
pub struct ObjectsPlan {
    pub n: usize,
    pub seed: u64,
    pub jobs: usize,
    pub out: PathBuf,
    pub settings: Settings,
    /// A second configuration, run on the same objects.
    pub compare: Option<PathBuf>,
    /// The simulator every episode runs on.
    pub sim: Engine,
}

/// One object's outcome under one configuration.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Result1 {
    pub success: bool,
    pub failure: Option<Failure>,
    pub final_error_ratio: Option<f64>,
    pub max_tracking_error_ratio: Option<f64>,
    pub max_grip_n: Option<f64>,
    /// How far the object moved along the contact normals while held at its release pose (m,
    /// signed; see `Outcome::hold_sag_m`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hold_sag_m: Option<f64>,
    /// The launcher's message, for a run that failed as a run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

impl Result1 {
    fn of(result: &EpisodeResult) -> Self {
        let failure = result.failure();
        match result {
            EpisodeResult::Finished(s) => Self {
                success: s.outcome.success,
                failure,
                final_error_ratio: s.outcome.final_error_ratio.is_finite().then_some(s.outcome.final_error_ratio),
                max_tracking_error_ratio: Some(s.outcome.max_tracking_error_ratio),
                max_grip_n: Some(s.outcome.max_grip_n),
                hold_sag_m: s.outcome.hold_sag_m,
                error: None,
            },
            EpisodeResult::Failed { message, .. } => Self {
                success: false,
                failure,
                final_error_ratio: None,
                max_tracking_error_ratio: None,
                max_grip_n: None,
                hold_sag_m: None,
                error: Some(message.clone()),
            },
        }
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ObjectRow {
    #[serde(flatten)]
    pub draw: Draw,
    pub file: String,
    pub result: Result1,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compare: Option<Result1>,
}

/// Success rates over one configuration's objects.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Rates {
    pub config: String,
    pub overall: Rate,
    /// Friction ≥ 0.4 (up to 300 g): the acceptance set.
    pub friction_from_0_4: Rate,
    pub by_shape: Vec<(String, Rate)>,
    pub by_mass_g: Vec<(String, Rate)>,
    pub by_friction: Vec<(String, Rate)>,
    pub by_motion: Vec<(String, Rate)>,
    pub failures: FailureCounts,
    /// Held to the end, but with a final error above the paper's bound (no failure class).
    #[serde(default)]
    pub inaccurate: usize,
    /// The steady-state sag along the contact normals per mass band, over the objects still
    /// held when the hold ended.
    #[serde(default)]
    pub sag_by_mass_g: Vec<(String, Sag)>,
}

/// The hold's sag along the contact normals over a set of objects, as a share of the
/// translation's scale (5 mm).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Sag {
    pub objects: usize,
    pub median_ratio: f64,
    pub max_ratio: f64,
}

impl Sag {
    fn of(ratios: Vec<f64>) -> Self {
        let objects = ratios.len();
        let max_ratio = ratios.iter().copied().fold(0.0, f64::max);
        Self { objects, median_ratio: median(ratios).unwrap_or(0.0), max_ratio }
    }
}

/// |sag| over the translation's scale, for an object still held when the hold ended.
/// An object that moved the recorder's lost distance during the hold fell there, whichever
/// failure was judged first (a 297 g capsule's finger collision, palm down), and has no sag.
pub fn sag_ratio(result: &Result1) -> Option<f64> {
    let held = !matches!(result.failure, Some(Failure::ObjectLost | Failure::Grasp));
    let sag_m = result.hold_sag_m.filter(|m| held && m.abs() < inhand_recorder::LOST_DISTANCE_M)?;
    Some(sag_m.abs() / Task::TranslateY.scale())
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ObjectsReport {
    pub n: usize,
    pub seed: u64,
    pub preset: String,
    pub config_file: Option<String>,
    pub compare_file: Option<String>,
    pub gravity: String,
    /// The engine every episode ran on.
    #[serde(default = "rapier_name")]
    pub sim: String,
    pub distribution: String,
    pub rates: Rates,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compare_rates: Option<Rates>,
    pub objects: Vec<ObjectRow>,
    pub episodes: usize,
    pub wall_s: f64,
}

fn band_label(lo: f64, hi: f64, scale: f64) -> String {
    format!("{}–{}", lo * scale, hi * scale)
}

fn rates(config: String, rows: &[ObjectRow], result: impl Fn(&ObjectRow) -> Option<&Result1>) -> Rates {
    let over = |keep: &dyn Fn(&ObjectRow) -> bool| {
        let picked: Vec<&Result1> = rows.iter().filter(|r| keep(r)).filter_map(&result).collect();
        Rate::new(picked.iter().filter(|r| r.success).count(), picked.len())
    };
    let mut failures = FailureCounts::default();
    let mut inaccurate = 0;
    for r in rows.iter().filter_map(&result) {
        match r.failure {
            Some(f) => failures.add(f),
            None if !r.success => inaccurate += 1,
            None => {}
        }
    }
    let in_band = |v: f64, (lo, hi): (f64, f64)| v >= lo && v < hi || (hi == 1.2 || hi == 0.3) && v == hi;
    Rates {
        config,
        overall: over(&|_| true),
        friction_from_0_4: over(&|r| r.draw.friction >= GRIPPABLE_FRICTION),
        by_shape: SHAPES.iter().map(|s| (s.to_string(), over(&|r| r.draw.shape == *s))).collect(),
        by_mass_g: MASS_BANDS_KG
            .iter()
            .map(|&b| (band_label(b.0, b.1, 1000.0), over(&|r| in_band(r.draw.mass_kg, b))))
            .collect(),
        by_friction: FRICTION_BANDS
            .iter()
            .map(|&b| (band_label(b.0, b.1, 1.0), over(&|r| in_band(r.draw.friction, b))))
            .collect(),
        by_motion: MOTIONS.iter().map(|m| (m.to_string(), over(&|r| r.draw.motion == *m))).collect(),
        failures,
        inaccurate,
        sag_by_mass_g: MASS_BANDS_KG
            .iter()
            .map(|&b| {
                let ratios =
                    rows.iter().filter(|r| in_band(r.draw.mass_kg, b)).filter_map(&result).filter_map(sag_ratio);
                (band_label(b.0, b.1, 1000.0), Sag::of(ratios.collect()))
            })
            .collect(),
    }
}

/// The episodes of every object under `settings`, into `dir`.
fn launches(
    sim: Engine,
    draws: &[Draw],
    files: &[PathBuf],
    settings: &Settings,
    dir: &Path,
    tag: &str,
) -> Vec<RunOptions> {
    draws
        .iter()
        .zip(files)
        .map(|(d, file)| {
            // The paper's noise, on half of the objects.
            let noise = if d.noisy { crate::paper::NOISE } else { (0.0, 0.0) };
            let seed = 1 + d.index as u64;
            let episode = settings.episode(&file.display().to_string(), &d.motion, noise, seed);
            let out = dir.join(format!("object-{:03}", d.index));
            RunOptions {
                peer_timeout_ms: inhand_launcher::launcher::BATCH_PEER_TIMEOUT_MS,
                sim,
                ..batch_run(episode, out, format!("{tag}o{}", d.index))
            }
        })
        .collect()
}

pub fn run(plan: &ObjectsPlan, batch: Batch) -> Result<Option<ObjectsReport>, LaunchError> {
    let started = std::time::Instant::now();
    let fail =
        |path: &Path, e: std::io::Error| LaunchError::BadInput(BadInput::input(format!("{}", path.display()), e));
    let draws = draw(plan.n, plan.seed);
    let objects_dir = plan.out.join("objects");
    std::fs::create_dir_all(&objects_dir).map_err(|e| fail(&objects_dir, e))?;
    let mut files = Vec::new();
    for d in &draws {
        let file = objects_dir.join(format!("object-{:03}.toml", d.index));
        std::fs::write(&file, d.toml()).map_err(|e| fail(&file, e))?;
        files.push(file);
    }
    let tag = inhand_runtime::run::fresh_run_id();
    let mut all = launches(plan.sim, &draws, &files, &plan.settings, &plan.out.join("episodes"), &format!("{tag}a"));
    let compare_settings =
        plan.compare.as_ref().map(|file| Settings { config: Some(file.clone()), ..plan.settings.clone() });
    if let Some(settings) = &compare_settings {
        all.extend(launches(plan.sim, &draws, &files, settings, &plan.out.join("compare"), &format!("{tag}b")));
    }
    let Some(study) = run_study(&all, plan.jobs, "objects", batch, &plan.out)? else {
        return Ok(None);
    };
    let results = study.results.as_slice();
    // Logs of the episodes that succeeded are left out (about 4 MB each).
    for (launch, result) in all.iter().zip(results) {
        if result.success() {
            let _ = std::fs::remove_file(launch.out_dir().join("episode.log"));
        }
    }
    let (first, second) = results.split_at(draws.len());
    let rows: Vec<ObjectRow> = draws
        .into_iter()
        .zip(&files)
        .enumerate()
        .map(|(k, (draw, file))| ObjectRow {
            draw,
            file: file.display().to_string(),
            result: Result1::of(&first[k]),
            compare: second.get(k).map(Result1::of),
        })
        .collect();
    let name =
        |s: &Settings| s.config.as_ref().map_or(format!("{} preset", s.preset.name()), |f| f.display().to_string());
    let report = ObjectsReport {
        n: plan.n,
        seed: plan.seed,
        preset: plan.settings.preset.name().into(),
        config_file: plan.settings.config.as_ref().map(|f| f.display().to_string()),
        compare_file: plan.compare.as_ref().map(|f| f.display().to_string()),
        gravity: plan.settings.gravity.to_string(),
        sim: plan.sim.name().to_string(),
        distribution: DISTRIBUTION.into(),
        rates: rates(name(&plan.settings), &rows, |r| Some(&r.result)),
        compare_rates: compare_settings.as_ref().map(|s| rates(name(s), &rows, |r| r.compare.as_ref())),
        objects: rows,
        episodes: all.len(),
        wall_s: study.wall_s(started),
    };
    let json = plan.out.join("objects.json");
    let text = serde_json::to_string_pretty(&report).expect("the report serialises");
    std::fs::write(&json, text + "\n").map_err(|e| fail(&json, e))?;
    let svg = plan.out.join("objects.svg");
    plot::success_map(&report, &svg).map_err(|e| LaunchError::Summary(format!("{}: {e}", svg.display())))?;
    let sag_svg = plan.out.join("objects-sag.svg");
    plot::sag_against_mass(&report, &sag_svg)
        .map_err(|e| LaunchError::Summary(format!("{}: {e}", sag_svg.display())))?;
    Ok(Some(report))
}

/// Reports written before `sim` was recorded ran on rapier.
fn rapier_name() -> String {
    Engine::Rapier.name().into()
}

/// The distribution, as `objects.json` states it.
pub const DISTRIBUTION: &str = "shape uniform over sphere, cylinder, box, capsule; thickness along the grasp axis \
    28-50 mm uniform, spheres 40-50 mm (box x 28-60 mm; length: cylinder 60-120 mm, capsule 40-100 mm, box 60-150 mm); mass 10-300 g \
    log-uniform; friction 0.3-1.2 uniform; motion uniform over translate-y, rotate-y, figure-eight; the paper's \
    noise (5 mm, 0.3 N) on half";

/// Rows of a text table: each rate of `rates` (and of `compare`).
pub fn table(report: &ObjectsReport) -> String {
    let mut lines = vec![format!(
        "{} objects (seed {}), gravity {}, on {}, {:.0} s",
        report.n, report.seed, report.gravity, report.sim, report.wall_s
    )];
    let mut both = vec![&report.rates];
    both.extend(report.compare_rates.as_ref());
    for r in both {
        lines.push(format!("{}:", r.config));
        lines.push(format!("  all objects       {}", r.overall.display()));
        lines.push(format!("  friction ≥ 0.4    {}", r.friction_from_0_4.display()));
        let groups =
            [("shape", &r.by_shape), ("mass g", &r.by_mass_g), ("friction", &r.by_friction), ("motion", &r.by_motion)];
        for (what, group) in groups {
            let cells: Vec<String> =
                group.iter().map(|(k, rate)| format!("{k} {}/{}", rate.successes, rate.runs)).collect();
            lines.push(format!("  by {what:<14} {}", cells.join(", ")));
        }
        let mut failures: Vec<String> =
            r.failures.by_class().iter().filter(|(_, n)| *n > 0).map(|(c, n)| format!("{c} {n}")).collect();
        if r.inaccurate > 0 {
            failures.push(format!("final error above 0.2 {}", r.inaccurate));
        }
        lines.push(format!(
            "  failures          {}",
            if failures.is_empty() { "none".into() } else { failures.join(", ") }
        ));
        let sags: Vec<String> = r
            .sag_by_mass_g
            .iter()
            .map(|(k, s)| format!("{k} {:.3} (max {:.3})", s.median_ratio, s.max_ratio))
            .collect();
        lines.push(format!("  hold sag / 5 mm   {}", sags.join(", ")));
    }
    lines.join("\n")
}

/// Whether every object of the distribution can be set up (the pre-grasp reaches it).
pub fn reachable(draw: &Draw) -> Result<(), String> {
    let spec = draw.spec();
    spec.validate()?;
    let task = Task::from_name(&draw.motion).ok_or("motion")?;
    let timing = inhand_model::config::TimingConfig::default();
    Scenario::new(&spec, task, &timing, Default::default()).map(|_| ()).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn narrowed_ranges_bound_every_draw_and_a_range_of_one_value_is_that_value() {
        let ranges = Ranges { mass_kg: (0.1, 0.2), friction: (0.5, 0.5), thickness_m: (0.03, 0.045) };
        assert!(ranges.check().is_ok());
        for d in draw_within(200, 4, &ranges) {
            assert!((0.1..0.2).contains(&d.mass_kg), "{d:?}");
            assert_eq!(d.friction, 0.5);
            let thickness = match d.shape.as_str() {
                "box" => d.dimensions_m[1],
                _ => 2.0 * d.dimensions_m[0],
            };
            let thinnest = if d.shape == "sphere" { 0.04 } else { 0.03 };
            assert!((thinnest..0.045 + 1e-12).contains(&thickness), "{d:?}");
        }
        // The default ranges are the benchmark's distribution, draw for draw.
        assert_eq!(draw_within(30, 9, &Ranges::default()), draw(30, 9));
        let wrong = Ranges { mass_kg: (0.3, 0.1), ..Ranges::default() };
        assert_eq!(wrong.check().unwrap_err(), "mass_kg 0.3,0.1: a range LOW,HIGH within 0.001–2, LOW ≤ HIGH");
    }

    #[test]
    fn only_an_object_still_in_the_hand_after_the_hold_has_a_sag() {
        let result = |failure: Option<Failure>, sag_m: f64| Result1 {
            success: failure.is_none(),
            failure,
            final_error_ratio: Some(0.01),
            max_tracking_error_ratio: Some(0.02),
            max_grip_n: Some(1.5),
            hold_sag_m: Some(sag_m),
            error: None,
        };
        assert!((sag_ratio(&result(None, -0.0005)).unwrap() - 0.1).abs() < 1e-12);
        assert_eq!(sag_ratio(&result(Some(Failure::ObjectLost), -0.0005)), None);
        // It fell during the hold, and a finger collision was judged first.
        assert_eq!(sag_ratio(&result(Some(Failure::FingerCollision), -0.26)), None);
    }

    #[test]
    fn the_distribution_is_seeded_within_its_ranges_and_reachable() {
        let draws = draw(400, 7);
        assert_eq!(draws, draw(400, 7));
        assert_ne!(draws, draw(400, 8));
        for d in &draws {
            assert!((0.01..=0.3).contains(&d.mass_kg) && (0.3..=1.2).contains(&d.friction), "{d:?}");
            reachable(d).unwrap_or_else(|e| panic!("{d:?}: {e}"));
            let parsed = ObjectSpec::from_toml_str(&d.toml(), "f.toml").expect("a valid object file");
            assert_eq!(ObjectSpec { name: d.spec().name, ..parsed }, d.spec());
        }
        for shape in SHAPES {
            let count = draws.iter().filter(|d| d.shape == shape).count();
            assert!((60..140).contains(&count), "{shape}: {count} of 400");
        }
        let light = draws.iter().filter(|d| d.mass_kg < 0.055).count();
        // Log-uniform: half of the log range lies below √(10 · 300) ≈ 55 g.
        assert!((170..230).contains(&light), "{light} of 400 below 55 g");
    }
}
