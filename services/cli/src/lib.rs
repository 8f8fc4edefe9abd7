//! The `inhand` command line: the launcher that starts a run's four processes and names the
//! one that failed, batches of runs under a progress bar, the paper's sweeps and report, the
//! engines' cross-validation and the benchmarks.

pub mod ablate;
pub mod bad_input;
pub mod batch;
pub mod bench;
pub mod bridge;
pub mod cli;
pub mod crossval;
pub mod launcher;
pub mod local_run;
pub mod paper;
pub mod placement;
pub mod rate;
pub mod replay;
pub mod report;
pub mod root_cause;
pub mod settings;
pub mod shard;
pub mod sweep;
