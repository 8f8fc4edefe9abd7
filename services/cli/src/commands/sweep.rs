//! `inhand sweep`: the paper's noise sweeps and the sensor models'.

use super::{StudyArgs, batch_of, optional, part_written, user_or_run_error};
use inhand_launcher::bad_input::BadInput;
use inhand_studies::settings::Settings;
use inhand_studies::shard::Merged;
use inhand_studies::sweep::{Experiment, SweepPlan};
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
#[command(
    mut_arg("out", |a| a.help("Output directory (default runs/sweep-EXP)")),
    mut_arg("json", |a| a.help("Print sweep.json on the last line of standard output"))
)]
pub struct SweepCommand {
    /// Exp1: σ_f = 0, σ_p = 0.1 … 1.0 cm; Exp2: σ_p = 0.5 cm, σ_f = 0.1 … 1.0 N; the sensor
    /// models: correlation (τ 5 ms … 1 s at the paper's σ), tactel-pitch (1 … 10 mm),
    /// threshold (0.05 … 0.5 N), dropout (1 … 10 % of the time in bursts of 1–20 ms),
    /// latency (2 … 20 ms), pose-noise (0.5 … 5 mm and 0.005 … 0.05 rad); the sensors' timing:
    /// tactile-rate (1000 … 50 Hz), tactile-latency (0 … 50 ms at 100 Hz), pose-rate
    /// (1000 … 10 Hz), pose-latency (0 … 100 ms at 30 Hz).
    #[arg(long, value_enum)]
    pub exp: Experiment,
    /// Episodes per noise level, each with its own seed.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub runs: u32,
    /// Seed of the first episode; the others count up from it.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The controller (`--reference` defaults to the paper's step here).
    #[command(flatten)]
    pub settings: Settings,
    /// Keep every episode's log (about 4 MB each), not only the failed episodes'.
    #[arg(long)]
    pub keep_logs: bool,
    /// The simulator every episode runs on (pybullet and mujoco-py through the Python bridge).
    #[arg(long, value_enum, default_value_t = inhand_runtime::Engine::Rapier)]
    pub sim: inhand_runtime::Engine,
    #[command(flatten)]
    pub study: StudyArgs,
}

pub fn sweep(args: SweepCommand, merged: Option<Merged>) -> anyhow::Result<()> {
    let plan = SweepPlan {
        exp: args.exp,
        runs: args.runs as usize,
        jobs: args.study.jobs(),
        out: args.study.out_or(PathBuf::from("runs").join(format!("sweep-{}", args.exp.name()))),
        first_seed: args.seed,
        settings: args.settings,
        peer_timeout_ms: inhand_launcher::launcher::BATCH_PEER_TIMEOUT_MS,
        keep_logs: args.keep_logs,
        sim: args.sim,
    };
    plan.episode_settings().resolve().map_err(BadInput::cause)?;
    let Some(report) =
        inhand_studies::sweep::run_batch(&plan, batch_of(args.study.shard, merged)).map_err(user_or_run_error)?
    else {
        part_written(args.study.shard, &plan.out);
        return Ok(());
    };
    eprintln!(
        "{}, the {} preset{}, {} reference",
        report.exp.name(),
        report.preset,
        report.config_file.as_ref().map_or(String::new(), |f| format!(" with {f}")),
        report.reference
    );
    eprintln!("swept: {}", report.exp.swept_label());
    eprintln!(
        "{:>8} {:>10} {:>8} {:>5} {:>8} {:>6} {:>10} {:>10}  failures",
        "swept", "σ_p (m)", "σ_f (N)", "runs", "success", "rate", "err mean", "err var"
    );
    for level in &report.levels {
        let failures: Vec<String> =
            level.failures.by_class().iter().filter(|(_, n)| *n > 0).map(|(c, n)| format!("{c} {n}")).collect();
        eprintln!(
            "{:>8.3} {:>10.3} {:>8.2} {:>5} {:>8} {:>6} {:>10} {:>10}  {}",
            report.exp.swept_value(level),
            level.pos_noise_m,
            level.force_noise,
            level.runs,
            level.successes,
            optional(level.success_rate, 3),
            optional(level.final_error_mean, 3),
            optional(level.final_error_var, 5),
            failures.join(", ")
        );
    }
    let failures = inhand_studies::sweep::stats::FailureCounts::over(&report.levels);
    eprintln!(
        "{}: success rate {} as the paper counts it (successes / (runs − grasp failures); the paper, its own \
         controller on Vortex, Exp1 + Exp2: 0.873), {} over all runs; {} grasp failures, {} finger collisions, \
         {} surface changes, {} objects lost; {} episodes in {:.1} s -> {}",
        report.exp.name(),
        report.paper_rate.display(),
        report.rate_all_runs.display(),
        failures.grasp,
        failures.finger_collision,
        failures.surface_change,
        failures.object_lost,
        report.episodes,
        report.wall_s,
        plan.out.display()
    );
    args.study.print_json(&report)
}
