//! The `inhand` command line: argument types and the subcommands' bodies.

use clap::{Parser, Subcommand};
use inhand_shared::config::InhandConfig;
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
    /// Run one episode and write DIR/summary.json.
    ///
    /// For now the simulator and controller run in this process, in lockstep; the
    /// process-per-component loop over iceoryx2 is not built yet.
    Run(RunArgs),
    /// Print the default configuration as TOML (a valid `--config` file), or check a file.
    Config {
        /// Validate this file and print it with every default filled in.
        #[arg(long)]
        check: Option<PathBuf>,
    },
}

#[derive(Debug, clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct RunArgs {
    /// Simulator: rapier (pybullet is not available yet).
    #[arg(long, default_value = "rapier")]
    pub sim: String,
    /// Object preset (sphere, cylinder, box) or an object FILE.toml.
    #[arg(long, default_value = "cylinder")]
    pub object: String,
    /// Task: translate-y, rotate-y or figure-eight.
    #[arg(long, default_value = "translate-y")]
    pub motion: String,
    /// Contact position noise σ_p in metres (the noise injector is not built yet: only 0).
    #[arg(long, default_value_t = 0.0)]
    pub pos_noise: f64,
    /// Contact force noise σ_f in newtons (only 0 for now).
    #[arg(long, default_value_t = 0.0)]
    pub force_noise: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Controller gains and episode timing (see `inhand config`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Output directory (default runs/OBJECT-MOTION-SEED).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the summary as JSON on the last line of standard output.
    #[arg(long)]
    pub json: bool,
}

fn run(args: RunArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.sim == "rapier", "--sim {:?}: only rapier is available so far", args.sim);
    let task = inhand_shared::task::Task::from_name(&args.motion).ok_or_else(|| {
        anyhow::anyhow!("--motion {:?} is not one of translate-y, rotate-y, figure-eight", args.motion)
    })?;
    for (flag, value) in [("--pos-noise", args.pos_noise), ("--force-noise", args.force_noise)] {
        anyhow::ensure!(value.is_finite() && value >= 0.0, "{flag} {value}: must be a non-negative number");
        anyhow::ensure!(value == 0.0, "{flag} {value}: the noise injector is not built yet; only 0 runs");
    }
    let object = inhand_shared::object::ObjectSpec::resolve(&args.object)?;
    let config = match &args.config {
        Some(path) => InhandConfig::from_toml_file(path)?,
        None => InhandConfig::default(),
    };
    let out = args.out.clone().unwrap_or_else(|| {
        let name = std::path::Path::new(&args.object).file_stem().map(|s| s.to_string_lossy().into_owned());
        PathBuf::from("runs").join(format!("{}-{}-{}", name.unwrap_or_default(), task.name(), args.seed))
    });
    let summary = crate::episode::run_in_process(&object, task, &config, args.seed)?;
    std::fs::create_dir_all(&out)?;
    let json = serde_json::to_string_pretty(&summary)?;
    std::fs::write(out.join("summary.json"), &json)?;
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
        out.join("summary.json").display()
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
