//! The simulator as a component of a run: the runtime's source role over the rapier episode.
//! It owns time and the episode's phases; the runtime publishes each state, filters the
//! commands that answer it and paces the steps (lockstep or real time).

use crate::episode::Simulation;
use crate::scene::SceneError;
use iceoryx2::prelude::Service;
use inhand_frames::{GroundTruth, JointCommand, SimState};
use inhand_model::hand::HandModel;
use inhand_runtime::Run;
use inhand_runtime::source::ipc::{SourceError, run_source};
use inhand_runtime::source::{Source, SourceReport};

/// Why the simulator stopped: a peer, or the scene that could not be built.
pub type SimProcessError = SourceError<SceneError>;

impl Source for Simulation {
    fn observe(&self) -> (SimState, GroundTruth) {
        Simulation::observe(self)
    }

    fn advance(&mut self, command: &JointCommand) {
        Simulation::advance(self, command)
    }
}

/// Runs one episode, in lockstep or (`--realtime`) at wall-clock rate.
pub fn run<S: Service>(run: &Run) -> Result<SourceReport, SimProcessError> {
    run_source::<S, _, _>(run, HandModel::shadow().joint_limits(), |run_tag| {
        Simulation::for_episode(&run.episode, run_tag)
    })
}
