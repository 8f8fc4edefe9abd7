//! `inhand report`: reruns the paper's evaluation from scratch and writes a Markdown page that
//! sets every measured figure beside the paper's. Fig. 7–9: translation, rotation and the
//! figure eight of the three objects with and without noise; Fig. 10–12: both sweeps.
//! Nothing on the page is copied from an earlier run.

use crate::paper;
use crate::settings::Settings;
use crate::sweep::stats::{FailureCounts, Rate, overall_rates};
use crate::sweep::{Experiment, SweepPlan, SweepReport};
use inhand_launcher::batch::{EpisodeResult, run_all};
use inhand_launcher::launcher::{LaunchError, batch_run};
use inhand_model::config::Preset;
use inhand_model::task::Task;
use inhand_recorder::read_log;
use inhand_recorder::{Line, Trajectory, overlay_svg};
use inhand_runtime::RunOptions;
use inhand_runtime::run::fresh_run_id;
use plotters::style::RGBColor;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const OBJECTS: [&str; 3] = ["sphere", "cylinder", "box"];
const COLOURS: [RGBColor; 3] = [RGBColor(31, 119, 180), RGBColor(44, 160, 44), RGBColor(148, 103, 189)];
const NOISY_COLOURS: [RGBColor; 3] = [RGBColor(140, 190, 230), RGBColor(150, 215, 150), RGBColor(200, 175, 225)];

#[derive(Debug, Clone)]
pub struct ReportPlan {
    pub out: PathBuf,
    /// Runs per sweep level (the paper: 10).
    pub runs: usize,
    pub jobs: usize,
    /// The controller of every episode; the sweeps' reference is the paper's step unless it
    /// names one.
    pub settings: Settings,
}

/// The figures' episodes: every object × task, without and with noise.
fn figure_launches(plan: &ReportPlan) -> Vec<RunOptions> {
    let tag = fresh_run_id();
    let mut launches = Vec::new();
    for task in Task::ALL {
        for object in OBJECTS {
            for (noisy, noise) in [(false, (0.0, 0.0)), (true, paper::NOISE)] {
                let name = format!("{object}-{}{}", task.name(), if noisy { "-noise" } else { "" });
                let episode = plan.settings.episode(object, task.name(), noise, 1);
                let (out, run_id) = (plan.out.join("episodes").join(&name), format!("{tag}f{}", launches.len()));
                launches.push(batch_run(episode, out, run_id));
            }
        }
    }
    launches
}

/// Runs everything and writes `DIR/report.md` with its figures.
pub fn run(plan: &ReportPlan) -> Result<PathBuf, LaunchError> {
    let started = std::time::Instant::now();
    let fail = |file: &Path, e: &dyn std::fmt::Display| LaunchError::Summary(format!("{}: {e}", file.display()));
    std::fs::create_dir_all(&plan.out).map_err(|e| fail(&plan.out, &e))?;
    let launches = figure_launches(plan);
    let results = run_all(&launches, plan.jobs, "figures")?;
    for task in Task::ALL {
        let file = plan.out.join(format!("{}.svg", task.name()));
        figure(task, &launches, &results, &file).map_err(|e| fail(&file, &e))?;
    }
    let mut sweeps = Vec::new();
    for exp in [Experiment::Exp1, Experiment::Exp2] {
        let sweep = SweepPlan {
            exp,
            runs: plan.runs,
            jobs: plan.jobs,
            out: plan.out.join(exp.name()),
            first_seed: 1,
            settings: plan.settings.clone(),
            peer_timeout_ms: inhand_launcher::launcher::BATCH_PEER_TIMEOUT_MS,
            keep_logs: false,
            sim: inhand_runtime::Engine::Rapier,
        };
        sweeps.push(crate::sweep::run(&sweep)?);
    }
    let page = plan.out.join("report.md");
    let text = markdown(plan, &launches, &results, &sweeps, started.elapsed().as_secs_f64());
    std::fs::write(&page, text).map_err(|e| fail(&page, &e))?;
    Ok(page)
}

/// One figure: the reference and every object's trajectory, without (dark) and with (light) noise.
fn figure(task: Task, launches: &[RunOptions], results: &[EpisodeResult], file: &Path) -> Result<(), String> {
    let mut series: Vec<Line> = Vec::new();
    let mut reference = None;
    for (launch, result) in launches.iter().zip(results) {
        if launch.episode.motion != task.name() || result.summary().is_none() {
            continue;
        }
        let log = read_log(&launch.out_dir().join("episode.log")).map_err(|e| e.to_string())?;
        let mut trajectory = Trajectory::default();
        for record in &log.records {
            if let Some(command) = &record.command {
                trajectory.add(&record.truth, command);
            }
        }
        let lines = trajectory.lines(task);
        let k = OBJECTS.iter().position(|o| *o == launch.episode.object).unwrap_or(0);
        let noisy = launch.episode.pos_noise > 0.0;
        let label = format!("{}{}", launch.episode.object, if noisy { " (noise)" } else { "" });
        series.push((label, lines.achieved, if noisy { NOISY_COLOURS[k] } else { COLOURS[k] }));
        reference.get_or_insert((lines.reference, lines.x_label, lines.y_label));
    }
    let Some((reference, x_label, y_label)) = reference else {
        return Err("no episode of this task finished".into());
    };
    series.insert(0, ("reference".into(), reference, RGBColor(214, 39, 40)));
    let title = format!("{}: objects against the reference", task.name());
    overlay_svg(file, &title, x_label, y_label, &series)
}

fn markdown(
    plan: &ReportPlan,
    launches: &[RunOptions],
    results: &[EpisodeResult],
    sweeps: &[SweepReport],
    wall_s: f64,
) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# inhand: the paper's evaluation, measured\n");
    let _ = writeln!(
        md,
        "Every figure on this page was measured by the `inhand report` run that wrote it ({} episodes in {:.0} s \
         of wall time on a machine with {} cores), on the rapier simulator. The paper's figures are from its §4 \
         (Vortex physics engine).\n",
        results.len() + sweeps.iter().map(|s| s.episodes).sum::<usize>(),
        wall_s,
        inhand_launcher::batch::default_jobs()
    );
    let figures_reference = plan.settings.resolve().map_or("?", |c| c.timing.reference.name());
    let sweeps_reference = sweeps.first().map_or("?", |s| s.reference.as_str());
    let _ = writeln!(
        md,
        "The controller: the **{}** preset{}. {} References: {} for the tracking figures, {} for the sweeps \
         (the paper's: a step). Every number is set beside the paper's only with this controller named; where it is \
         not the paper's (`--preset paper`), the difference is inhand's changes: `inhand ablate` measures each alone.\n",
        plan.settings.preset.name(),
        plan.settings.config.as_ref().map_or(String::new(), |f| format!(" with {} over it", f.display())),
        if plan.settings.preset == Preset::Paper && plan.settings.config.is_none() {
            "This is what the paper specifies (eq. 1–6, raw readings, no spacing guard), with inhand's choices where it is silent (docs/design.md)."
        } else {
            "This is not the paper preset: see `inhand config --preset paper` for that."
        },
        figures_reference,
        sweeps_reference,
    );

    let _ = writeln!(md, "## Tracking (Fig. 7–9)\n");
    let _ = writeln!(
        md,
        "Noise, where marked: σ_p = {} cm on contact positions, σ_f = {} N on force magnitudes (the paper's). \
         Paper: maximum tracking error below {:.0} %.\n",
        paper::NOISE.0 * 100.0,
        paper::NOISE.1,
        paper::MAX_TRACKING_ERROR * 100.0
    );
    let _ = writeln!(
        md,
        "| motion | object | noise | success | failure | max tracking error | rms | final error | worst joint: cycles within 0.02 rad of a limit, smallest margin |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    let mut worst: f64 = 0.0;
    for (launch, result) in launches.iter().zip(results) {
        let noise = if launch.episode.pos_noise > 0.0 { "yes" } else { "no" };
        let (e, o) = (&launch.episode, result.summary().map(|s| &s.outcome));
        let joint = result.summary().map_or_else(|| "–".to_string(), |s| crate::worst_joint_text(&s.joint_margins));
        match o {
            Some(o) => {
                worst = worst.max(o.max_tracking_error_ratio);
                let failure = o.failure.map_or("–".to_string(), |f| f.name().to_string());
                let _ = writeln!(
                    md,
                    "| {} | {} | {noise} | {} | {failure} | {:.1} % | {:.1} % | {:.1} % | {joint} |",
                    e.motion,
                    e.object,
                    o.success,
                    o.max_tracking_error_ratio * 100.0,
                    o.rms_tracking_error_ratio * 100.0,
                    o.final_error_ratio * 100.0
                );
            }
            None => {
                let failure = result.failure().map_or("–".to_string(), |f| f.name().to_string());
                let _ = writeln!(md, "| {} | {} | {noise} | false | {failure} | – | – | – | – |", e.motion, e.object);
            }
        }
    }
    let _ = writeln!(
        md,
        "\nWorst maximum tracking error: **{:.1} %** (paper: below {:.0} %).\n",
        worst * 100.0,
        paper::MAX_TRACKING_ERROR * 100.0
    );
    for task in Task::ALL {
        let _ = writeln!(md, "![{0}]({0}.svg)\n", task.name());
    }

    let _ = writeln!(md, "## Noise sensitivity (Fig. 10–12)\n");
    let levels: Vec<_> = sweeps.iter().flat_map(|s| &s.levels).collect();
    let runs = sweeps.first().and_then(|s| s.levels.first()).map_or(0, |l| l.runs);
    let failures = FailureCounts::over(levels.iter().copied());
    let (paper_formula, all_runs) = overall_rates(levels.iter().copied());
    let papers = paper::paper_rate();
    let _ = writeln!(
        md,
        "Cylinder, 0.5 cm {sweeps_reference} along y, {runs} runs per level with distinct seeds. Every rate two ways, \
         with its 95 % Wilson interval: as the paper counts it, successes / (runs − grasp failures), and over all \
         runs. The paper's column is the paper's own controller on Vortex.\n"
    );
    let _ = writeln!(md, "| | measured ({} preset) | paper |", plan.settings.preset.name());
    let _ = writeln!(md, "|---|---|---|");
    let _ = writeln!(
        md,
        "| success rate, Exp1 + Exp2, the paper's formula | **{}** | {} |",
        paper_formula.display(),
        papers.display()
    );
    let _ = writeln!(
        md,
        "| success rate, Exp1 + Exp2, over all runs | {} | {} |",
        all_runs.display(),
        Rate::new(papers.successes, 200).display()
    );
    for sweep in sweeps {
        let _ = writeln!(
            md,
            "| {}: paper's formula / all runs | {} / {} | – |",
            sweep.exp.name(),
            sweep.paper_rate.display(),
            sweep.rate_all_runs.display()
        );
    }
    let _ = writeln!(md, "| grasp failures | {} | {} |", failures.grasp, paper::GRASP_FAILURES);
    let _ = writeln!(md, "| finger collisions | {} | {} |", failures.finger_collision, paper::FINGER_COLLISIONS);
    let _ = writeln!(md, "| surface changes | {} | {} |", failures.surface_change, paper::SURFACE_CHANGES);
    let _ = writeln!(md, "| objects lost | {} | – |", failures.object_lost);
    let _ = writeln!(md, "| timeouts, components died | {}, {} | – |", failures.timeout, failures.component_died);
    let lost: usize = levels.iter().map(|l| l.episodes_with_contacts_lost).sum();
    let _ = writeln!(md, "| episodes in which a fingertip lost its contact for good | {lost} | – |");
    for sweep in sweeps {
        let _ = writeln!(md, "\n### {} ({:.0} s)\n", sweep.exp.name(), sweep.wall_s);
        let _ = writeln!(md, "| σ_p (cm) | σ_f (N) | success rate | failures | final error mean | variance |");
        let _ = writeln!(md, "|---|---|---|---|---|---|");
        for level in &sweep.levels {
            let failures: Vec<String> =
                level.failures.by_class().iter().filter(|(_, n)| *n > 0).map(|(c, n)| format!("{c} {n}")).collect();
            let _ = writeln!(
                md,
                "| {:.1} | {:.1} | {} ({}/{}) | {} | {} | {} |",
                level.pos_noise_m * 100.0,
                level.force_noise,
                percent(level.success_rate),
                level.successes,
                level.runs - level.failures.grasp,
                if failures.is_empty() { "–".to_string() } else { failures.join(", ") },
                level.final_error_mean.map_or("–".into(), |m| format!("{:.1} %", m * 100.0)),
                level.final_error_var.map_or("–".into(), |v| format!("{v:.2e}")),
            );
        }
        for plot in ["outcomes", "error_mean", "error_variance"] {
            let _ = writeln!(md, "\n![{0} {plot}]({0}/{plot}.svg)", sweep.exp.name());
        }
    }
    md
}

fn percent(rate: Option<f64>) -> String {
    rate.map_or("–".to_string(), |r| format!("{:.1} %", r * 100.0))
}
