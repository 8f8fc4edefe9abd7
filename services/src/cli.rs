//! The `inhand` command line: argument types and the subcommands' bodies.

use crate::launcher::{Launch, LaunchError, Simulator, fresh_run_id};
use clap::{Parser, Subcommand};
use inhand_shared::config::InhandConfig;
use inhand_shared::episode::EpisodeArgs;
use inhand_shared::layout::protocol_layout;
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
    /// Run one episode as four processes (simulator, noise injector, controller, recorder)
    /// in lockstep over iceoryx2; writes DIR/summary.json, DIR/episode.log, DIR/trajectory.svg.
    Run(RunCommand),
    /// Print the default configuration as TOML (a valid `--config` file), or check a file.
    Config {
        /// Validate this file and print it with every default filled in.
        #[arg(long)]
        check: Option<PathBuf>,
    },
}

#[derive(Debug, clap::Args)]
pub struct RunCommand {
    /// The simulator process.
    #[arg(long, value_enum, default_value = "rapier")]
    pub sim: Simulator,
    #[command(flatten)]
    pub episode: EpisodeArgs,
    /// Output directory (default runs/OBJECT-MOTION-SEED).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run id shared by the processes (default: a fresh one).
    #[arg(long)]
    pub run_id: Option<String>,
    /// A component silent this long is taken for dead.
    #[arg(long, default_value_t = 2000)]
    pub peer_timeout_ms: u64,
    /// Print the summary as JSON on the last line of standard output.
    #[arg(long)]
    pub json: bool,
}

/// A failure of the user's input (exit code 2) rather than of the run (exit code 1).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

fn run(args: RunCommand) -> anyhow::Result<()> {
    // Everything is checked before any process starts.
    let episode = args.episode.resolve().map_err(|e| BadInput(e.to_string()))?;
    let run_id = args.run_id.clone().unwrap_or_else(fresh_run_id);
    inhand_shared::transport::validate_run_id(&run_id).map_err(|e| BadInput(e.to_string()))?;
    let out = args.out.clone().unwrap_or_else(|| {
        let stem = std::path::Path::new(&args.episode.object).file_stem().map(|s| s.to_string_lossy().into_owned());
        PathBuf::from("runs").join(format!("{}-{}-{}", stem.unwrap_or_default(), episode.task.name(), episode.seed))
    });
    let launch = Launch {
        episode: args.episode.clone(),
        sim: args.sim,
        out: out.clone(),
        run_id,
        peer_timeout_ms: args.peer_timeout_ms,
    };
    let summary = crate::launcher::launch(&launch).map_err(|e| match e {
        LaunchError::BadInput(m) => anyhow::Error::new(BadInput(m)),
        LaunchError::NoPybullet => anyhow::Error::new(BadInput(e.to_string())),
        other => anyhow::Error::new(other),
    })?;
    let o = &summary.outcome;
    eprintln!(
        "{} {}: success {} (failure {:?}), final error {:.3}, max tracking error {:.3}, rms {:.3}; {} cycles in {:.2} s -> {}",
        summary.object,
        summary.motion,
        o.success,
        o.failure,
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

/// Runs a parsed command; errors are one line for `main` to print.
pub fn execute(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Layout { json } => print_layout(json),
        Command::Run(args) => run(args),
        Command::Config { check } => {
            let config = match check {
                Some(path) => InhandConfig::from_toml_file(&path)?,
                None => InhandConfig::default(),
            };
            print!("{}", config.to_toml());
            Ok(())
        }
    }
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
