//! `inhand merge`: a sharded study's parts, combined, and its report run on them.

use crate::cli::Command;
use clap::Parser;
use inhand_launcher::bad_input::BadInput;
use std::path::PathBuf;

/// Merges the parts in `dirs` and runs their study's report on the merged results.
pub fn merge(dirs: &[PathBuf], out: Option<PathBuf>, json: bool) -> anyhow::Result<()> {
    let merged = inhand_studies::shard::merge(dirs).map_err(BadInput::cause)?;
    let mut args = vec!["inhand".to_string()];
    args.extend(merged.command.iter().cloned());
    if let Some(out) = out {
        args.extend(["--out".to_string(), out.display().to_string()]);
    }
    if json {
        args.push("--json".into());
    }
    let cli = crate::cli::Cli::try_parse_from(&args)
        .map_err(|e| BadInput::input(format!("merge: the parts' command `{}` does not parse", args.join(" ")), e))?;
    match &cli.command {
        Command::Sweep(_)
        | Command::Ablate(_)
        | Command::Bench { what: super::bench::BenchCommand::Objects { .. } } => {}
        _ => {
            return Err(
                BadInput::rule(format!("merge: `{}` is not a study that shards", merged.command.join(" "))).into()
            );
        }
    }
    crate::cli::execute_merged(cli, Some(merged))
}
