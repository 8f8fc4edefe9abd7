//! `summary.json`: the fields DESIGN §5 names, then the metrics.

use super::RecorderError;
use super::log::LogHeader;
use super::metrics::Outcome;
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub sim: String,
    pub object: String,
    pub motion: String,
    pub pos_noise_m: f64,
    pub force_noise: f64,
    pub seed: u64,
    #[serde(flatten)]
    pub outcome: Outcome,
    /// Wall time of the run (the launcher's, from the first spawn to the last exit).
    pub wall_s: f64,
}

impl Summary {
    /// The summary of the episode the log `header` describes.
    pub fn new(header: &LogHeader, outcome: Outcome, wall_s: f64) -> Self {
        Self {
            sim: header.sim.clone(),
            object: header.object.clone(),
            motion: header.motion.clone(),
            pos_noise_m: header.pos_noise_m,
            force_noise: header.force_noise,
            seed: header.seed,
            outcome,
            wall_s,
        }
    }

    pub fn write(&self, path: &Path) -> Result<(), RecorderError> {
        let text = serde_json::to_string_pretty(self).expect("summary serialises");
        std::fs::write(path, text + "\n")
            .map_err(|e| RecorderError::Output { file: path.display().to_string(), message: e.to_string() })
    }

    pub fn read(path: &Path) -> Result<Self, RecorderError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| RecorderError::Output { file: file.clone(), message: e.to_string() })?;
        serde_json::from_str(&text).map_err(|e| RecorderError::Output { file, message: e.to_string() })
    }
}
