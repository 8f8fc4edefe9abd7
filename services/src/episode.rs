//! One episode in one process: the rapier simulator and the controller stepped in lockstep,
//! with the recorder's metrics. The process-per-component loop over iceoryx2 will run the same
//! components; this is the in-process path for tests and until that split lands.

use crate::controller::Controller;
use crate::recorder::metrics::{EpisodeMetrics, Outcome};
use inhand_shared::config::InhandConfig;
use inhand_shared::hand::HandModel;
use inhand_shared::object::ObjectSpec;
use inhand_shared::task::Task;
use inhand_sim_rapier::Simulation;
use serde::Serialize;

/// What `summary.json` holds (DESIGN §5).
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub sim: &'static str,
    pub object: String,
    pub motion: &'static str,
    pub pos_noise_m: f64,
    pub force_noise: f64,
    pub seed: u64,
    #[serde(flatten)]
    pub outcome: Outcome,
    pub wall_s: f64,
}

/// Runs one noise-free episode in this process.
pub fn run_in_process(object: &ObjectSpec, task: Task, config: &InhandConfig, seed: u64) -> anyhow::Result<Summary> {
    let started = std::time::Instant::now();
    let mut sim = Simulation::new(object, task, &config.timing, seed)?;
    let mut controller = Controller::new(HandModel::shadow(), config.controller.clone(), config.timing.clone(), task);
    let mut metrics = EpisodeMetrics::new(task);
    while sim.seq() < sim.total_steps() {
        let (state, truth) = sim.observe();
        let command = controller.step(&state);
        metrics.add(&truth, &command);
        sim.advance(&command);
    }
    Ok(Summary {
        sim: "rapier",
        object: object.name.clone(),
        motion: task.name(),
        pos_noise_m: 0.0,
        force_noise: 0.0,
        seed,
        outcome: metrics.outcome(),
        wall_s: started.elapsed().as_secs_f64(),
    })
}
