//! Many episodes at once: each one a full `inhand run` (four processes, its own run id),
//! `jobs` of them in parallel, under a progress bar. Sweeps, the report and crossval use it.

use crate::launcher::{LaunchError, launch};
use indicatif::{ProgressBar, ProgressStyle};
use inhand_recorder::{Failure, Summary};
use inhand_runtime::RunOptions;
use std::sync::Mutex;
use std::sync::mpsc;

/// The number of cores, the default number of parallel episodes.
pub use crate::placement::cores as default_jobs;

/// What became of one episode: its summary, or the failure the launcher saw.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeResult {
    Finished(Box<Summary>),
    /// The run failed as a run (a component died, or it timed out): it counts as that class.
    Failed {
        failure: Failure,
        message: String,
    },
}

impl EpisodeResult {
    pub fn success(&self) -> bool {
        matches!(self, Self::Finished(s) if s.outcome.success)
    }

    pub fn failure(&self) -> Option<Failure> {
        match self {
            Self::Finished(s) => s.outcome.failure,
            Self::Failed { failure, .. } => Some(*failure),
        }
    }

    /// The final error ratio of an episode that got past the grasp with a finite error.
    pub fn final_error(&self) -> Option<f64> {
        match self {
            Self::Finished(s)
                if s.outcome.failure != Some(Failure::Grasp) && s.outcome.final_error_ratio.is_finite() =>
            {
                Some(s.outcome.final_error_ratio)
            }
            _ => None,
        }
    }

    pub fn summary(&self) -> Option<&Summary> {
        match self {
            Self::Finished(s) => Some(s),
            Self::Failed { .. } => None,
        }
    }
}

/// A run that failed as a run: the class the recorder wrote into its summary (it tells a dead
/// peer from a silent one), else the launcher's view.
fn failed_run(error: &LaunchError, out: &std::path::Path) -> EpisodeResult {
    let recorded = Summary::read(&out.join("summary.json")).ok().and_then(|s| s.outcome.failure);
    let failure = recorded.unwrap_or(match error {
        LaunchError::ComponentFailed { .. } => Failure::ComponentDied,
        _ => Failure::Timeout,
    });
    EpisodeResult::Failed { failure, message: error.to_string() }
}

/// Runs every launch, `jobs` at a time, and returns the results in the launches' order.
/// Bad input or missing binaries stop the batch: every episode would fail the same way.
pub fn run_all(launches: &[RunOptions], jobs: usize, label: &str) -> Result<Vec<EpisodeResult>, LaunchError> {
    let bar = ProgressBar::new(launches.len() as u64).with_message(label.to_string());
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} episodes, {elapsed} elapsed, eta {eta}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let next = Mutex::new(0usize);
    let (tx, rx) = mpsc::channel();
    let results = std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, launches.len().max(1)) {
            let tx = tx.clone();
            let next = &next;
            scope.spawn(move || {
                loop {
                    let index = {
                        let mut n = next.lock().expect("not poisoned");
                        *n += 1;
                        *n - 1
                    };
                    let Some(one) = launches.get(index) else { break };
                    if tx.send((index, launch(one))).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        let mut results: Vec<Option<EpisodeResult>> = (0..launches.len()).map(|_| None).collect();
        for (index, result) in rx {
            bar.inc(1);
            let out = &launches[index].out_dir();
            let result = match result {
                Ok(summary) => EpisodeResult::Finished(Box::new(summary)),
                Err(
                    e @ (LaunchError::ComponentFailed { .. } | LaunchError::Stalled { .. } | LaunchError::Timeout(_)),
                ) => failed_run(&e, out),
                Err(e) => {
                    // Stop handing out work; the running episodes finish.
                    *next.lock().expect("not poisoned") = launches.len();
                    return Err(e);
                }
            };
            results[index] = Some(result);
        }
        Ok(results.into_iter().map(|r| r.expect("every episode reported")).collect())
    });
    bar.finish_and_clear();
    results
}
