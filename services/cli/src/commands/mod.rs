//! One module per command of `inhand`: its arguments and its body. What several share:
//! how a launch error becomes the user's or the run's, how a sharded study runs, and the
//! options of every sharded study (`StudyArgs`).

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
use std::path::{Path, PathBuf};

/// How a study of many episodes runs and where it writes: the options the sharded studies
/// (`sweep`, `ablate`, `bench objects`) share, each with one meaning. What they run (the
/// runs per level, the rows, the objects, the configuration) stays each study's own.
#[derive(Debug, clap::Args)]
pub struct StudyArgs {
    /// Episodes run in parallel (default: the number of cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=64))]
    pub jobs: Option<u32>,
    /// Output directory (default: the study's own under runs/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run only the K-th of N disjoint parts of the episodes (same seeds as the whole) and
    /// write them to DIR/shard.json; `inhand merge DIR…` combines the parts.
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Print the study's JSON (what it writes as DIR/STUDY.json) on the last line of standard
    /// output.
    #[arg(long)]
    pub json: bool,
}

impl StudyArgs {
    pub fn jobs(&self) -> usize {
        self.jobs.map_or_else(inhand_launcher::batch::default_jobs, |j| j as usize)
    }

    /// `--out`, else the study's `default`.
    pub fn out_or(&self, default: impl AsRef<Path>) -> PathBuf {
        self.out.clone().unwrap_or_else(|| default.as_ref().to_path_buf())
    }

    /// Prints `report` as the last line of standard output, if asked to.
    pub fn print_json(&self, report: &impl serde::Serialize) -> anyhow::Result<()> {
        if self.json {
            println!("{}", serde_json::to_string(report)?);
        }
        Ok(())
    }
}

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
