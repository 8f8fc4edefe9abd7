//! The `inhand` command line: argument types and the subcommands' bodies.

use clap::{Parser, Subcommand};
use inhand_launcher::batch::default_jobs;
use inhand_launcher::launcher::LaunchError;
use inhand_model::config::{InhandConfig, Preset, Reference};
use inhand_runtime::layout::protocol_layout;
use inhand_runtime::{EpisodeArgs, RunOptions};
use inhand_studies::settings::Settings;
use inhand_studies::shard::{Batch, Merged};
use inhand_studies::sweep::{Experiment, SweepPlan};
use std::path::PathBuf;

#[derive(Debug, Parser)]
#[command(name = "inhand", version, about = "In-hand manipulation of unknown objects from tactile contacts")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print every frame's type name, size, alignment and fields (the Python bridge checks its
    /// mirror against this).
    Layout {
        /// Machine-readable JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Print the protocol's whole contract as JSON for processes in other languages: frame
    /// layouts, phases, command flags, stream, node and event names, the domain prefix,
    /// service attributes, process names, rejection-count keys, exit codes, run options.
    Contract {
        /// JSON (the only format; the flag is there for scripts that say what they expect).
        #[arg(long)]
        json: bool,
    },
    /// Run one episode as four processes (simulator, noise injector, controller, recorder)
    /// in lockstep over iceoryx2; writes DIR/summary.json, DIR/episode.log, DIR/trajectory.svg,
    /// DIR/forces.svg (and DIR/episode.mcap with --mcap).
    Run(RunCommand),
    /// The paper's noise-sensitivity experiments (Fig. 10–12): 10 noise levels × --runs
    /// episodes of the cylinder's 0.5 cm step along y; writes DIR/sweep.json and plots.
    Sweep(SweepCommand),
    /// The paper's Exp1 and Exp2 for the paper's controller, for it with each of inhand's
    /// changes alone, and for inhand's: both success rates with intervals, the failure
    /// classes beside the paper's; writes DIR/ablation.md, .json and .svg.
    Ablate(AblateCommand),
    /// Rerun the paper's evaluation (Fig. 7–12) and write DIR/report.md with its figures,
    /// the measured figures beside the paper's.
    Report(ReportCommand),
    /// The same episodes (default: sphere, cylinder, box × translate-y, rotate-y, figure-eight,
    /// one seed) on rapier, PyBullet and MuJoCo; writes DIR/crossval.json (every summary, each
    /// pair's trajectory difference, contact forces, loop rates, the odd one out) and an
    /// overlaid trajectory plot per episode.
    Crossval(CrossvalCommand),
    /// Re-run a recorded episode deterministically: `--controller` feeds its sensed states to
    /// today's controller and compares the commands bit for bit (writes RUN_DIR/replay.json,
    /// and RUN_DIR/replay.svg when they differ; exit 1 when they do); `--open-loop` drives a
    /// simulator with its recorded commands and compares the object's trajectory (writes
    /// RUN_DIR/replay-open-loop/; exit 1 when the recorded engine does not reproduce it).
    Replay(ReplayCommand),
    /// Export a run: `inhand export mcap RUN_DIR` writes an MCAP recording for Foxglove.
    Export {
        #[command(subcommand)]
        what: ExportCommand,
    },
    /// Combine the parts of a study run with `--shard K/N` (sweep, ablate, bench objects),
    /// each DIR holding one part's shard.json, into the JSON and figures of the whole study.
    Merge {
        /// The parts' output directories, all N of them, in any order.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where the whole study's outputs go (default: the study's own default directory).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the study's JSON on the last line of standard output.
        #[arg(long)]
        json: bool,
    },
    /// Benchmarks: `inhand bench latency`, `inhand bench objects`.
    Bench {
        #[command(subcommand)]
        what: BenchCommand,
    },
    /// The peer process of the latency benchmark's ping-pong baselines (started by it).
    #[command(hide = true)]
    BenchPeer {
        #[arg(long, value_enum)]
        transport: PeerTransport,
        /// The iceoryx2 service root, or the socket's path.
        #[arg(long)]
        name: String,
        #[arg(long)]
        spin: bool,
        /// The iceoryx2 events (the loop's).
        #[arg(long, value_enum, default_value = "futex")]
        events: inhand_runtime::service::Events,
    },
    /// Print one episode's setup as JSON (what a simulator process needs beyond the frames:
    /// the hand's URDF and starting posture, the object and its pose, servos, phases). The
    /// PyBullet bridge reads it, so that both engines start from the same numbers.
    #[command(hide = true)]
    Scene {
        #[command(flatten)]
        episode: EpisodeArgs,
        /// Include the run's frame tag for this run id.
        #[arg(long)]
        run_id: Option<String>,
    },
    /// Print the iceoryx2 configuration inhand's processes use (its per-user prefix and root
    /// path), as the file iceoryx2's own tools read: `mkdir -p config && inhand iox2-config >
    /// config/iceoryx2.toml`, then `iox2 service list` from that directory lists a run's streams.
    Iox2Config,
    /// Print the default configuration as TOML (a valid `--config` file), or check a file.
    Config {
        /// Validate this file and print it with every key of the preset filled in.
        #[arg(long)]
        check: Option<PathBuf>,
        /// The configuration to print (or to fill the checked file's missing keys from).
        #[arg(long, value_enum, default_value = "inhand")]
        preset: Preset,
    },
}

#[derive(Debug, clap::Args)]
pub struct RunCommand {
    #[command(flatten)]
    pub options: RunOptions,
    /// Also write DIR/episode.mcap (as `inhand export mcap`) after the episode.
    #[arg(long)]
    pub mcap: bool,
    /// Print the summary as JSON on the last line of standard output.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("mode").required(true).args(["controller", "open_loop"])))]
pub struct ReplayCommand {
    /// A run's output directory (or its episode.log).
    pub run_dir: PathBuf,
    /// Replay the recorded sensed states through the controller; compare its commands.
    #[arg(long)]
    pub controller: bool,
    /// Replay the recorded commands through a simulator; compare the object's trajectory.
    #[arg(long)]
    pub open_loop: bool,
    /// With --controller: a config file whose keys are set over the recorded configuration.
    #[arg(long, conflicts_with = "open_loop")]
    pub config: Option<PathBuf>,
    /// With --open-loop: the engine to drive (default: the recorded one).
    #[arg(long, value_enum, conflicts_with = "controller")]
    pub sim: Option<inhand_runtime::Engine>,
    /// With --open-loop: where the replayed run goes (default RUN_DIR/replay-open-loop).
    #[arg(long, conflicts_with = "controller")]
    pub out: Option<PathBuf>,
    /// Print the comparison as JSON on the last line of standard output.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Subcommand)]
pub enum ExportCommand {
    /// An MCAP recording with Foxglove's protobuf schemas, in simulated time: the hand's links,
    /// the object (true and sensed) as frame transforms; a 3-D scene per cycle (the hand, the
    /// object, contact points, force arrows); joints, forces, phase and the summary as JSON
    /// channels; the URDF as an attachment.
    Mcap {
        /// A run's output directory (or its episode.log).
        run_dir: PathBuf,
        /// The recording (default RUN_DIR/episode.mcap).
        #[arg(short = 'o', long)]
        out: Option<PathBuf>,
    },
}

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// The default episode as `inhand run` runs it, under each placement side by side: wall
    /// time, context switches, CPU time and (with --syscalls) system calls per cycle, each
    /// process's peak resident memory, the run's shared memory; writes DIR/bench-episode.json.
    Episode {
        /// Episodes per placement.
        #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=1000))]
        runs: u32,
        /// The placements to compare, comma-separated (`core` is the default, `free` the old one).
        #[arg(long, value_enum, value_delimiter = ',', default_values_t = [inhand_runtime::Placement::Core, inhand_runtime::Placement::Free])]
        placement: Vec<inhand_runtime::Placement>,
        /// Also count the system calls of one more episode under `strace -f -c`.
        #[arg(long)]
        syscalls: bool,
        /// Output directory.
        #[arg(long, default_value = "runs/bench-episode")]
        out: PathBuf,
        /// Print bench-episode.json on the last line of standard output.
        #[arg(long)]
        json: bool,
    },
    /// The loop's per-hop latency, cycle time, simulator and controller step from the frame
    /// headers' CLOCK_MONOTONIC stamps, beside a raw iceoryx2 and a Unix-socket ping-pong
    /// measured in the same run; writes DIR/latency.json and DIR/latency.svg.
    Latency {
        /// Control cycles of the loop (2500 … 120000: a figure eight of the cylinder), and round trips of
        /// each baseline.
        #[arg(long, default_value_t = 20_000, value_parser = clap::value_parser!(u32).range(2500..=120_000))]
        cycles: u32,
        /// Busy-poll instead of blocking (for machines with a core per process to spare).
        #[arg(long)]
        spin: bool,
        /// Where the loop's processes run (as `inhand run --placement`: one core by default);
        /// both ends of each baseline run on the loop's control core unless `free`.
        #[arg(long, value_enum, default_value = "core")]
        placement: inhand_runtime::Placement,
        /// The loop's and the iceoryx2 baseline's events (as `inhand run --events`).
        #[arg(long, value_enum, default_value = "futex")]
        events: inhand_runtime::service::Events,
        /// Output directory.
        #[arg(long, default_value = "runs/bench-latency")]
        out: PathBuf,
        /// Print the figures as JSON on the last line of standard output.
        #[arg(long)]
        json: bool,
    },
    /// Generalisation over randomised objects: N objects drawn from a documented distribution
    /// (sphere, cylinder, box, capsule; 28–50 mm thick, spheres 40–50 mm; 10–300 g log-uniform; friction
    /// 0.3–1.2), each with a motion, half with the paper's noise, run as ordinary episodes;
    /// writes DIR/objects.json (every object, its outcome, rates with 95 % intervals by shape,
    /// mass, friction and motion) and DIR/objects.svg (the success map over mass × friction).
    Objects {
        /// Objects to draw.
        #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u32).range(1..=100_000))]
        n: u32,
        /// Seed of the draw (the same seed gives the same objects).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Episodes run in parallel (default: the number of cores).
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..=64))]
        jobs: Option<u32>,
        /// Output directory.
        #[arg(long, default_value = "runs/bench-objects")]
        out: PathBuf,
        #[command(flatten)]
        settings: Settings,
        /// A second config file (over the same preset), run on the same objects side by side.
        #[arg(long)]
        compare: Option<PathBuf>,
        /// Run only the K-th of N disjoint parts of the episodes (same seeds as the whole) and
        /// write them to DIR/shard.json; `inhand merge DIR…` combines the parts.
        #[arg(long)]
        shard: Option<inhand_studies::shard::Shard>,
        /// Print objects.json on the last line of standard output.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum PeerTransport {
    Iceoryx2,
    Uds,
}

#[derive(Debug, clap::Args)]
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
    /// Episodes run in parallel (default: the number of cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub jobs: Option<u32>,
    /// Output directory (default runs/sweep-EXP).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Seed of the first episode; the others count up from it.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The controller (`--reference` defaults to the paper's step here).
    #[command(flatten)]
    pub settings: Settings,
    /// Keep every episode's log (about 4 MB each), not only the failed episodes'.
    #[arg(long)]
    pub keep_logs: bool,
    /// The simulator every episode runs on (pybullet and mujoco through the Python bridge).
    #[arg(long, value_enum, default_value_t = inhand_runtime::Engine::Rapier)]
    pub sim: inhand_runtime::Engine,
    /// Run only the K-th of N disjoint parts of the episodes (same seeds as the whole) and
    /// write them to DIR/shard.json; `inhand merge DIR…` combines the parts.
    #[arg(long)]
    pub shard: Option<inhand_studies::shard::Shard>,
    /// Print sweep.json on the last line of standard output.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, clap::Args)]
pub struct AblateCommand {
    /// Output directory.
    #[arg(long, default_value = "runs/ablation")]
    pub out: PathBuf,
    /// Episodes per noise level (the paper: 10).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub runs: u32,
    /// Episodes run in parallel (default: the number of cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub jobs: Option<u32>,
    /// The rows to run, comma-separated (default: paper, paper+opposition-blend,
    /// paper+spacing-guard, paper+contact-filter, paper+force-filter, paper+adaptive-grip,
    /// inhand); also inhand-opposition-blend, inhand-spacing-guard, inhand-contact-filter,
    /// inhand-force-filter, inhand-adaptive-grip (inhand's controller with that one change
    /// taken back).
    #[arg(long, value_delimiter = ',')]
    pub variants: Vec<String>,
    /// A config file every row's key is set over (e.g. other timing).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Skip the friction × spread map of where the paper's planner works.
    #[arg(long)]
    pub no_map: bool,
    /// Instead of the rows, the factorial over what the paper leaves open: the reading of u
    /// (accumulate, offset) × the force reading (normal, total) × when the force branch starts
    /// (grasp, release) × the engine (rapier, mujoco-elliptic, mujoco-pyramidal) × the
    /// fingertips' spread (20, 22, 34 mm), the paper preset at σ_p 0.5 cm and σ_f 0.3 N.
    #[arg(long)]
    pub factorial: bool,
    /// The factorial's episodes per cell (the same seeds 1 … N in every cell).
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub cell_runs: u32,
    /// The factorial's engines, comma-separated (default: all three).
    #[arg(long, value_delimiter = ',')]
    pub engines: Vec<String>,
    /// Run only the K-th of N disjoint parts of the episodes (same seeds as the whole) and
    /// write them to DIR/shard.json; `inhand merge DIR…` combines the parts.
    #[arg(long)]
    pub shard: Option<inhand_studies::shard::Shard>,
    /// Print ablation.json on the last line of standard output.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, clap::Args)]
pub struct CrossvalCommand {
    /// Output directory.
    #[arg(long, default_value = "runs/crossval")]
    pub out: PathBuf,
    /// Objects (presets or FILE.toml), comma-separated or repeated.
    #[arg(long = "object", value_delimiter = ',', default_values_t = inhand_studies::crossval::DEFAULT_OBJECTS.map(String::from))]
    pub objects: Vec<String>,
    /// Motions, comma-separated or repeated.
    #[arg(long = "motion", value_delimiter = ',', default_values_t = inhand_studies::crossval::DEFAULT_MOTIONS.map(String::from))]
    pub motions: Vec<String>,
    /// Engines, comma-separated or repeated (at least two).
    #[arg(long = "engines", value_delimiter = ',', value_enum, default_values_t = inhand_runtime::Engine::ALL)]
    pub engines: Vec<inhand_runtime::Engine>,
    /// The seed of every episode.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub settings: Settings,
    /// Episodes at once (1 keeps the engines' loop rates comparable).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub jobs: u32,
    /// Print crossval.json on the last line of standard output.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, clap::Args)]
pub struct ReportCommand {
    /// Output directory.
    #[arg(long, default_value = "runs/report")]
    pub out: PathBuf,
    /// Episodes per sweep level (the paper: 10).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub runs: u32,
    /// Episodes run in parallel (default: the number of cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub jobs: Option<u32>,
    /// The controller (the sweeps' `--reference` defaults to the paper's step).
    #[command(flatten)]
    pub settings: Settings,
}

pub use inhand_launcher::bad_input::BadInput;

/// A launch error as `main` reports it: the user's input (exit 2) or the run's failure (exit 1).
fn user_or_run_error(e: LaunchError) -> anyhow::Error {
    match e {
        LaunchError::BadInput(bad) => anyhow::Error::new(bad),
        e if e.is_bad_input() => anyhow::Error::new(BadInput::cause(e)),
        e => anyhow::Error::new(e),
    }
}

fn run(args: RunCommand) -> anyhow::Result<()> {
    // Everything is checked before any process starts.
    let run = args.options.resolve().map_err(BadInput::cause)?;
    let out = run.out.clone();
    let launched = inhand_launcher::launcher::launch_run(&run);
    // The recording is written for a failed episode too: its log holds what happened.
    if args.mcap && out.join("episode.log").is_file() {
        match (export_mcap(&out, None), &launched) {
            (Err(e), Ok(_)) => return Err(e),
            // The run's own failure is the error to report.
            (Err(e), Err(_)) => eprintln!("inhand: --mcap: {e:#}"),
            (Ok(()), _) => {}
        }
    }
    let summary = launched.map_err(user_or_run_error)?;
    let o = &summary.outcome;
    eprintln!(
        "{} {}: {}, final error {:.3}, max tracking error {:.3}, rms {:.3}; {} cycles in {:.2} s -> {}",
        summary.object,
        summary.motion,
        match o.failure {
            Some(failure) => format!("failed ({})", failure.name()),
            None if o.success => "success".to_string(),
            None => "failed (final error above the bound)".to_string(),
        },
        o.final_error_ratio,
        o.max_tracking_error_ratio,
        o.rms_tracking_error_ratio,
        o.cycles,
        summary.wall_s,
        out.display()
    );
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    }
    Ok(())
}

fn replay(args: ReplayCommand) -> anyhow::Result<()> {
    let log = inhand_runtime::log::log_path(&args.run_dir);
    let dir = log.parent().unwrap_or(std::path::Path::new("."));
    if args.controller {
        let result =
            inhand_studies::replay::controller(&args.run_dir, args.config.as_deref(), &dir.join("replay.svg"))?;
        let json = serde_json::to_string_pretty(&result)?;
        std::fs::write(dir.join("replay.json"), &json)?;
        eprintln!("{}", inhand_studies::replay::controller_table(&result));
        if args.json {
            println!("{}", serde_json::to_string(&result)?);
        }
        if let Some(first) = &result.first_difference {
            anyhow::bail!("the replayed commands differ from the recorded ones from cycle {} on", first.seq);
        }
        return Ok(());
    }
    let result = inhand_studies::replay::open_loop(&args.run_dir, args.sim, args.out.as_deref())?;
    std::fs::write(std::path::Path::new(&result.out).join("replay.json"), serde_json::to_string_pretty(&result)?)?;
    eprintln!("{}", inhand_studies::replay::open_loop_table(&result));
    if args.json {
        println!("{}", serde_json::to_string(&result)?);
    }
    if result.expected_bit_exact && !result.bit_exact {
        anyhow::bail!("the engine that recorded the episode did not reproduce it (lockstep is deterministic)");
    }
    Ok(())
}

fn export_mcap(run_dir: &std::path::Path, out: Option<&std::path::Path>) -> anyhow::Result<()> {
    let started = std::time::Instant::now();
    let written = inhand_export::export_run(run_dir, out).map_err(BadInput::cause)?;
    eprintln!(
        "{}: {} messages, {:.1} MB in {:.2} s",
        written.path.display(),
        written.messages,
        written.bytes as f64 / 1e6,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// How a study's episodes are to be had: a part of them (`--shard`), merged parts, or all.
fn batch_of(shard: Option<inhand_studies::shard::Shard>, merged: Option<Merged>) -> Batch {
    merged.map(Batch::Merged).or(shard.map(Batch::Part)).unwrap_or_default()
}

/// What a study that ran only its part says.
fn part_written(shard: Option<inhand_studies::shard::Shard>, out: &std::path::Path) {
    if let Some(shard) = shard {
        eprintln!(
            "part {shard} -> {}; `inhand merge` with the other parts' directories writes the whole study",
            out.join(inhand_studies::shard::SHARD_FILE).display()
        );
    }
}

fn sweep(args: SweepCommand, merged: Option<Merged>) -> anyhow::Result<()> {
    let plan = SweepPlan {
        exp: args.exp,
        runs: args.runs as usize,
        jobs: args.jobs.map_or_else(default_jobs, |j| j as usize),
        out: args.out.unwrap_or_else(|| PathBuf::from("runs").join(format!("sweep-{}", args.exp.name()))),
        first_seed: args.seed,
        settings: args.settings,
        peer_timeout_ms: inhand_launcher::launcher::BATCH_PEER_TIMEOUT_MS,
        keep_logs: args.keep_logs,
        sim: args.sim,
    };
    plan.episode_settings().resolve().map_err(BadInput::cause)?;
    let Some(report) =
        inhand_studies::sweep::run_batch(&plan, batch_of(args.shard, merged)).map_err(user_or_run_error)?
    else {
        part_written(args.shard, &plan.out);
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
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    }
    Ok(())
}

fn crossval(args: CrossvalCommand) -> anyhow::Result<()> {
    // Every episode's input is checked before any process starts.
    for object in &args.objects {
        for motion in &args.motions {
            args.settings.episode(object, motion, (0.0, 0.0), args.seed).resolve().map_err(BadInput::cause)?;
        }
    }
    let mut engines = Vec::new();
    for engine in &args.engines {
        if !engines.contains(engine) {
            engines.push(*engine);
        }
    }
    if engines.len() < 2 {
        return Err(BadInput::rule(format!(
            "--engines: {} distinct engine{} given ({}); crossval compares two or more",
            engines.len(),
            if engines.len() == 1 { "" } else { "s" },
            engines.iter().map(|e| e.name()).collect::<Vec<_>>().join(", ")
        ))
        .into());
    }
    if let Some(&python) = engines.iter().find(|e| e.is_python()) {
        inhand_launcher::launcher::require_bridge(python).map_err(user_or_run_error)?;
    }
    std::fs::create_dir_all(&args.out).map_err(|e| BadInput::input(format!("--out {}", args.out.display()), e))?;
    let plan = inhand_studies::crossval::CrossvalPlan {
        out: args.out.clone(),
        objects: args.objects,
        motions: args.motions,
        engines,
        seed: args.seed,
        settings: args.settings,
        jobs: args.jobs as usize,
    };
    let report = inhand_studies::crossval::run(&plan).map_err(user_or_run_error)?;
    eprintln!("{}", inhand_studies::crossval::table(&report));
    eprintln!("-> {}", args.out.display());
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    }
    Ok(())
}

fn ablate(args: AblateCommand, merged: Option<Merged>) -> anyhow::Result<()> {
    if args.factorial {
        return factorial(args, merged);
    }
    let variants = if args.variants.is_empty() {
        inhand_studies::ablate::VARIANTS.into_iter().filter(|v| v.default).collect()
    } else {
        let names: Vec<&str> = inhand_studies::ablate::VARIANTS.iter().map(|v| v.name).collect();
        args.variants
            .iter()
            .map(|name| {
                inhand_studies::ablate::variant(name)
                    .ok_or_else(|| BadInput::rule(format!("--variants {name}: not one of {}", names.join(", "))))
            })
            .collect::<Result<_, _>>()?
    };
    if let Some(config) = &args.config {
        InhandConfig::from_toml_file(config).map_err(BadInput::cause)?;
    }
    let plan = inhand_studies::ablate::AblationPlan {
        out: args.out.clone(),
        runs: args.runs as usize,
        jobs: args.jobs.map_or_else(default_jobs, |j| j as usize),
        variants,
        base_file: args.config,
        map: !args.no_map,
    };
    let Some(report) = inhand_studies::ablate::run(&plan, batch_of(args.shard, merged)).map_err(user_or_run_error)?
    else {
        part_written(args.shard, &plan.out);
        return Ok(());
    };
    eprintln!("{}", inhand_studies::ablate::table(&report));
    eprintln!(
        "{} episodes in {:.0} s -> {}",
        report.rows.iter().map(|r| r.episodes).sum::<usize>(),
        report.wall_s,
        args.out.display()
    );
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    }
    Ok(())
}

fn optional(value: Option<f64>, decimals: usize) -> String {
    value.map_or_else(|| "-".to_string(), |v| format!("{v:.decimals$}"))
}

fn report(args: ReportCommand) -> anyhow::Result<()> {
    // The figures run with the settings as given, the sweeps with the paper's step by default.
    let step = args.settings.or_reference(Reference::Step);
    for settings in [&args.settings, &step] {
        settings.resolve().map_err(BadInput::cause)?;
    }
    let plan = inhand_studies::report::ReportPlan {
        out: args.out,
        runs: args.runs as usize,
        jobs: args.jobs.map_or_else(default_jobs, |j| j as usize),
        settings: args.settings,
    };
    let page = inhand_studies::report::run(&plan).map_err(user_or_run_error)?;
    println!("{}", page.display());
    Ok(())
}

/// Runs a parsed command; errors are one line for `main` to print.
pub fn execute(cli: Cli) -> anyhow::Result<()> {
    execute_merged(cli, None)
}

/// `inhand ablate --factorial`: the cells' episodes, or a part of them, or merged parts.
fn factorial(args: AblateCommand, merged: Option<Merged>) -> anyhow::Result<()> {
    if !args.variants.is_empty() {
        return Err(BadInput::rule("--factorial: its cells are fixed; --variants names the other table's rows").into());
    }
    if let Some(config) = &args.config {
        InhandConfig::from_toml_file(config).map_err(BadInput::cause)?;
    }
    let engines: Vec<&str> = args.engines.iter().map(String::as_str).collect();
    let plan = inhand_studies::ablate::factorial::FactorialPlan {
        out: args.out.clone(),
        runs_per_cell: args.cell_runs as usize,
        jobs: args.jobs.map_or_else(default_jobs, |j| j as usize),
        cells: inhand_studies::ablate::factorial::cells(&engines).map_err(user_or_run_error)?,
        base_file: args.config,
    };
    let Some(report) =
        inhand_studies::ablate::factorial::run(&plan, batch_of(args.shard, merged)).map_err(user_or_run_error)?
    else {
        part_written(args.shard, &plan.out);
        return Ok(());
    };
    eprintln!("{}", inhand_studies::ablate::factorial::table(&report));
    eprintln!(
        "{} episodes in {:.0} s -> {}",
        report.rows.iter().map(|r| r.runs).sum::<usize>(),
        report.wall_s,
        args.out.display()
    );
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    }
    Ok(())
}

/// Merges the parts in `dirs` and runs their study's report on the merged results.
fn merge(dirs: &[PathBuf], out: Option<PathBuf>, json: bool) -> anyhow::Result<()> {
    let merged = inhand_studies::shard::merge(dirs).map_err(BadInput::cause)?;
    let mut args = vec!["inhand".to_string()];
    args.extend(merged.command.iter().cloned());
    if let Some(out) = out {
        args.extend(["--out".to_string(), out.display().to_string()]);
    }
    if json {
        args.push("--json".into());
    }
    let cli = Cli::try_parse_from(&args)
        .map_err(|e| BadInput::input(format!("merge: the parts' command `{}` does not parse", args.join(" ")), e))?;
    match &cli.command {
        Command::Sweep(_) | Command::Ablate(_) | Command::Bench { what: BenchCommand::Objects { .. } } => {}
        _ => {
            return Err(
                BadInput::rule(format!("merge: `{}` is not a study that shards", merged.command.join(" "))).into()
            );
        }
    }
    execute_merged(cli, Some(merged))
}

/// Runs a parsed command; a study takes its results from `merged` if given.
fn execute_merged(cli: Cli, merged: Option<Merged>) -> anyhow::Result<()> {
    match cli.command {
        Command::Merge { dirs, out, json } => merge(&dirs, out, json),
        Command::Layout { json } => print_layout(json),
        Command::Contract { json: _ } => {
            println!("{}", serde_json::to_string(&inhand_runtime::contract::contract())?);
            Ok(())
        }
        Command::Run(args) => run(args),
        Command::Sweep(args) => sweep(args, merged),
        Command::Report(args) => report(args),
        Command::Ablate(args) => ablate(args, merged),
        Command::Crossval(args) => crossval(args),
        Command::Replay(args) => replay(args),
        Command::Export { what: ExportCommand::Mcap { run_dir, out } } => export_mcap(&run_dir, out.as_deref()),
        Command::Bench { what: BenchCommand::Objects { n, seed, jobs, out, settings, compare, shard, json } } => {
            settings.resolve().map_err(BadInput::cause)?;
            if let Some(file) = &compare {
                Settings { file: Some(file.clone()), ..settings.clone() }
                    .resolve()
                    .map_err(|e| BadInput::input("--compare", e))?;
            }
            let jobs = jobs.map_or_else(default_jobs, |j| j as usize);
            let plan =
                inhand_studies::objects::ObjectsPlan { n: n as usize, seed, jobs, out: out.clone(), settings, compare };
            let Some(report) =
                inhand_studies::objects::run(&plan, batch_of(shard, merged)).map_err(user_or_run_error)?
            else {
                part_written(shard, &out);
                return Ok(());
            };
            eprintln!("{}", inhand_studies::objects::table(&report));
            eprintln!("-> {}", out.display());
            if json {
                println!("{}", serde_json::to_string(&report)?);
            }
            Ok(())
        }
        Command::Bench { what: BenchCommand::Episode { runs, placement, syscalls, out, json } } => {
            let report = crate::bench::episode::run(runs as usize, &placement, syscalls, &out)?;
            eprintln!("{}", crate::bench::episode::table(&report));
            eprintln!("-> {}", out.display());
            if json {
                println!("{}", serde_json::to_string(&report)?);
            }
            Ok(())
        }
        Command::Bench { what: BenchCommand::Latency { cycles, spin, placement, events, out, json } } => {
            let report = crate::bench::latency(cycles as usize, spin, placement, events, &out)?;
            eprintln!("{}", crate::bench::table(&report));
            eprintln!("-> {}", out.display());
            if json {
                println!("{}", serde_json::to_string(&report)?);
            }
            Ok(())
        }
        Command::BenchPeer { transport, name, spin, events } => {
            match transport {
                PeerTransport::Iceoryx2 => {
                    inhand_runtime::with_service!(events, S => crate::bench::pingpong::iceoryx2_peer::<S>(&name, spin))?
                }
                PeerTransport::Uds => crate::bench::pingpong::uds_peer(std::path::Path::new(&name), spin)?,
            }
            Ok(())
        }
        Command::Iox2Config => {
            print!("{}", toml::to_string(&inhand_runtime::transport::inhand_config()?)?);
            Ok(())
        }
        Command::Scene { episode, run_id } => print_scene(&episode, run_id.as_deref()),
        Command::Config { check, preset } => {
            let config = InhandConfig::load(preset, check.as_deref()).map_err(BadInput::cause)?;
            print!("{}", config.to_toml());
            Ok(())
        }
    }
}

fn print_scene(args: &EpisodeArgs, run_id: Option<&str>) -> anyhow::Result<()> {
    #[derive(serde::Serialize)]
    struct SceneJson {
        run_tag: u64,
        #[serde(flatten)]
        scenario: inhand_model::scenario::Scenario,
    }
    let episode = args.resolve().map_err(BadInput::cause)?;
    if let Some(id) = run_id {
        inhand_runtime::run::validate_run_id(id).map_err(BadInput::cause)?;
    }
    let scenario = inhand_model::scenario::Scenario::for_episode(&episode)?;
    let run_tag = run_id.map_or(0, inhand_runtime::run::run_tag);
    println!("{}", serde_json::to_string(&SceneJson { run_tag, scenario })?);
    Ok(())
}

fn print_layout(json: bool) -> anyhow::Result<()> {
    let layout = protocol_layout();
    if json {
        println!("{}", serde_json::to_string(&layout)?);
        return Ok(());
    }
    println!("frame version {}, iceoryx2 {}", layout.frame_version, layout.iceoryx2_version);
    for ty in &layout.types {
        println!("\n{} ({}): {} bytes, align {}", ty.name, ty.type_name, ty.size, ty.align);
        for f in &ty.fields {
            println!("  {:>4}  {:<32} {:<24} {:>4} bytes", f.offset, f.name, f.type_name, f.size);
        }
    }
    Ok(())
}
