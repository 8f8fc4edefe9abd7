//! `inhand replay`: a recorded episode through today's controller, or its commands through a simulator.

use std::path::PathBuf;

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

pub fn replay(args: ReplayCommand) -> anyhow::Result<()> {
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
