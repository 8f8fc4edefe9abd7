//! The `inhand` command line: the commands and their dispatch; each command's arguments and
//! body are its module under `commands`.

use crate::commands;
pub use crate::commands::ablate::AblateCommand;
pub use crate::commands::bench::{BenchCommand, PeerTransport};
pub use crate::commands::crossval::CrossvalCommand;
pub use crate::commands::export::ExportCommand;
pub use crate::commands::replay::ReplayCommand;
pub use crate::commands::report::ReportCommand;
pub use crate::commands::run::RunCommand;
pub use crate::commands::sweep::SweepCommand;
use clap::{Parser, Subcommand};
pub use inhand_launcher::bad_input::BadInput;
use inhand_model::config::{InhandConfig, Preset};
use inhand_runtime::EpisodeArgs;
use inhand_studies::shard::Merged;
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
    /// DIR/forces.svg (and DIR/episode.mcap with --mcap, DIR/episode.gif with --video).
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
    /// Export a run: `inhand export mcap RUN_DIR` writes an MCAP recording for Foxglove,
    /// `inhand export video RUN_DIR` an animated GIF, `inhand export frame RUN_DIR` a PNG.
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
    /// Print one object drawn from `inhand bench objects`' distribution, as JSON: what was
    /// drawn (shape, dimensions, mass, friction) and its object file's TOML. The Gymnasium
    /// environment's `object="random"` reads it.
    #[command(hide = true)]
    DrawObject {
        /// The draw's seed: the same seed gives the same object on any machine.
        #[arg(long)]
        seed: u64,
        /// The mass's range, LOW,HIGH (kg; log-uniform; default 0.01,0.3).
        #[arg(long, value_parser = range_of)]
        mass_kg: Option<(f64, f64)>,
        /// The friction's range, LOW,HIGH (default 0.3,1.2).
        #[arg(long, value_parser = range_of)]
        friction: Option<(f64, f64)>,
        /// The thickness across the grasp axis, LOW,HIGH (m; default 0.028,0.05; spheres at least 0.04).
        #[arg(long, value_parser = range_of)]
        thickness_m: Option<(f64, f64)>,
    },
    /// Print what a controller may know of an episode, as JSON: the task, its reference's
    /// displacement per manipulate cycle, the timing and phases, the hand's joint names and
    /// limits, the palm's pose, gravity and the configuration; nothing of the object. A Python
    /// controller's `reset` and the Gymnasium environment read it.
    Episode {
        #[command(flatten)]
        episode: EpisodeArgs,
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
        /// Print every key instead (its default, the paper preset's value, its range, unit and
        /// meaning) as Markdown: docs/config.md.
        #[arg(long, conflicts_with = "check")]
        markdown: bool,
    },
}

impl Command {
    /// Whether the command only prints (no run, no file written): a closed pipe may end it
    /// as it ends other Unix tools (`inhand layout | head`), where a run must clean up first.
    pub fn only_prints(&self) -> bool {
        matches!(
            self,
            Command::Layout { .. }
                | Command::Contract { .. }
                | Command::Episode { .. }
                | Command::DrawObject { .. }
                | Command::Scene { .. }
                | Command::Config { .. }
                | Command::Iox2Config
        )
    }
}

/// Runs a parsed command; errors are one line for `main` to print.
pub fn execute(cli: Cli) -> anyhow::Result<()> {
    execute_merged(cli, None)
}

/// The merged parts' own command, parsed: a study that shards, or bad input.
fn merged_study(args: &[String], merged: &Merged) -> anyhow::Result<Cli> {
    let cli = Cli::try_parse_from(args)
        .map_err(|e| BadInput::input(format!("merge: the parts' command `{}` does not parse", args.join(" ")), e))?;
    match &cli.command {
        Command::Sweep(_)
        | Command::Ablate(_)
        | Command::Bench { what: commands::bench::BenchCommand::Objects { .. } } => Ok(cli),
        _ => Err(BadInput::rule(format!("merge: `{}` is not a study that shards", merged.command.join(" "))).into()),
    }
}

/// Runs a parsed command; a study takes its results from `merged` if given.
fn execute_merged(cli: Cli, merged: Option<Merged>) -> anyhow::Result<()> {
    match cli.command {
        Command::Merge { dirs, out, json } => {
            let (args, merged) = commands::merge::merge(&dirs, out, json)?;
            execute_merged(merged_study(&args, &merged)?, Some(merged))
        }
        Command::Layout { json } => commands::introspect::print_layout(json),
        Command::Contract { json: _ } => {
            println!("{}", serde_json::to_string(&inhand_runtime::contract::contract())?);
            Ok(())
        }
        Command::Run(args) => commands::run::run(args),
        Command::Sweep(args) => commands::sweep::sweep(args, merged),
        Command::Report(args) => commands::report::report(args),
        Command::Ablate(args) => commands::ablate::ablate(args, merged),
        Command::Crossval(args) => commands::crossval::crossval(args),
        Command::Replay(args) => commands::replay::replay(args),
        Command::Export { what: ExportCommand::Mcap { run_dir, out } } => {
            commands::export::export_mcap(&run_dir, out.as_deref())
        }
        Command::Export { what: ExportCommand::Video { run_dir, out, fps, speed, size } } => {
            let options = inhand_export::video::VideoOptions { fps, speed, width: size.width, height: size.height };
            commands::export::export_video(&run_dir, out.as_deref(), &options)
        }
        Command::Export { what: ExportCommand::Frame { run_dir, at, out, size } } => {
            commands::export::export_frame(&run_dir, at, out.as_deref(), size)
        }
        Command::Bench { what } => commands::bench::bench(what, merged),
        Command::BenchPeer { transport, name, spin, events } => {
            commands::bench::bench_peer(transport, &name, spin, events)
        }
        Command::Iox2Config => {
            print!("{}", toml::to_string(&inhand_runtime::transport::inhand_config()?)?);
            Ok(())
        }
        Command::Episode { episode } => {
            let episode = episode.resolve().map_err(BadInput::cause)?;
            println!("{}", serde_json::to_string(&inhand_model::brief::Brief::of(&episode))?);
            Ok(())
        }
        Command::DrawObject { seed, mass_kg, friction, thickness_m } => {
            let default = inhand_studies::objects::Ranges::default();
            let ranges = inhand_studies::objects::Ranges {
                mass_kg: mass_kg.unwrap_or(default.mass_kg),
                friction: friction.unwrap_or(default.friction),
                thickness_m: thickness_m.unwrap_or(default.thickness_m),
            };
            ranges.check().map_err(BadInput::rule)?;
            let draw = inhand_studies::objects::draw_within(1, seed, &ranges).remove(0);
            let toml = draw.toml();
            println!("{}", serde_json::json!({ "draw": draw, "toml": toml }));
            Ok(())
        }
        Command::Scene { episode, run_id } => commands::introspect::print_scene(&episode, run_id.as_deref()),
        Command::Config { markdown: true, .. } => {
            print!("{}", InhandConfig::markdown());
            Ok(())
        }
        Command::Config { check, preset, .. } => {
            let config = InhandConfig::load(preset, check.as_deref()).map_err(BadInput::cause)?;
            print!("{}", config.to_toml());
            Ok(())
        }
    }
}

/// A range on the command line: `LOW,HIGH`.
fn range_of(text: &str) -> Result<(f64, f64), String> {
    let parsed: Option<Vec<f64>> = text.split(',').map(|v| v.trim().parse().ok()).collect();
    match parsed.as_deref() {
        Some([lo, hi]) => Ok((*lo, *hi)),
        _ => Err(format!("{text:?}: a range is LOW,HIGH (two numbers)")),
    }
}
