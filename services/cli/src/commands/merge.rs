//! `inhand merge`: a sharded study's parts, combined, and the command line of its report (which
//! `cli.rs` parses and runs on them).

use inhand_launcher::bad_input::BadInput;
use inhand_studies::shard::Merged;
use std::path::PathBuf;

/// Merges the parts in `dirs`: the merged results, and the command line that runs their
/// study's report on them (`inhand` first).
pub fn merge(dirs: &[PathBuf], out: Option<PathBuf>, json: bool) -> anyhow::Result<(Vec<String>, Merged)> {
    let merged = inhand_studies::shard::merge(dirs).map_err(BadInput::cause)?;
    let mut args = vec!["inhand".to_string()];
    args.extend(merged.command.iter().cloned());
    if let Some(out) = out {
        args.extend(["--out".to_string(), out.display().to_string()]);
    }
    if json {
        args.push("--json".into());
    }
    Ok((args, merged))
}
