//! The validated episode: what every component computes from (the run's options resolved:
//! object, task, noise, seed, configuration and gravity).

use crate::config::InhandConfig;
use crate::gravity::Gravity;
use crate::object::ObjectSpec;
use crate::task::Task;

/// The validated episode: what every component computes from.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Episode {
    pub object: ObjectSpec,
    pub task: Task,
    pub pos_noise_m: f64,
    pub force_noise_n: f64,
    pub seed: u64,
    pub config: InhandConfig,
    pub gravity: Gravity,
}

impl Episode {
    /// What the noise injector models: the configuration's `[sensing]` table with the
    /// episode's white noise.
    pub fn sensing(&self) -> crate::config::SensingConfig {
        crate::config::SensingConfig {
            position_sigma_m: self.pos_noise_m,
            force_sigma_n: self.force_noise_n,
            ..self.config.sensing.clone()
        }
    }
}
