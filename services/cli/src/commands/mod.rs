//! One module per command of `inhand`: its arguments and its body. What several share:
//! how a launch error becomes the user's or the run's, and how a sharded study runs.

pub mod ablate;
pub mod bench;
pub mod crossval;
pub mod export;
pub mod introspect;
pub mod merge;
pub mod replay;
pub mod report;
pub mod run;
pub mod sweep;

use inhand_launcher::bad_input::BadInput;
use inhand_launcher::launcher::LaunchError;
use inhand_studies::shard::{Batch, Merged, Shard};

/// A launch error as `main` reports it: the user's input (exit 2) or the run's failure (exit 1).
pub(crate) fn user_or_run_error(e: LaunchError) -> anyhow::Error {
    match e {
        LaunchError::BadInput(bad) => anyhow::Error::new(bad),
        e if e.is_bad_input() => anyhow::Error::new(BadInput::cause(e)),
        e => anyhow::Error::new(e),
    }
}

/// How a study's episodes are to be had: a part of them (`--shard`), merged parts, or all.
pub(crate) fn batch_of(shard: Option<Shard>, merged: Option<Merged>) -> Batch {
    merged.map(Batch::Merged).or(shard.map(Batch::Part)).unwrap_or_default()
}

/// What a study that ran only its part says.
pub(crate) fn part_written(shard: Option<Shard>, out: &std::path::Path) {
    if let Some(shard) = shard {
        eprintln!(
            "part {shard} -> {}; `inhand merge` with the other parts' directories writes the whole study",
            out.join(inhand_studies::shard::SHARD_FILE).display()
        );
    }
}

pub(crate) fn optional(value: Option<f64>, decimals: usize) -> String {
    value.map_or_else(|| "-".to_string(), |v| format!("{v:.decimals$}"))
}
