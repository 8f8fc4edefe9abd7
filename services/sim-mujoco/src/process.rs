//! The simulator as a component of a run: the runtime's source role over the MuJoCo episode,
//! exactly as rapier's (`sim-rapier/src/process.rs`).

use crate::{SceneError, Simulation};
use iceoryx2::prelude::Service;
use inhand_model::hand::HandModel;
use inhand_runtime::Run;
use inhand_runtime::source::SourceReport;
use inhand_runtime::source::ipc::{SourceError, run_source};

/// Why the simulator stopped: a peer, or the scene that could not be built.
pub type SimProcessError = SourceError<SceneError>;

/// Runs one episode, in lockstep or (`--realtime`) at wall-clock rate.
pub fn run<S: Service>(run: &Run) -> Result<SourceReport, SimProcessError> {
    // The run's summary names the library it stepped with; without the report it goes on.
    inhand_runtime::provenance::report_engine_library(&run.out, "MuJoCo", crate::mujoco_version());
    run_source::<S, _, _>(&run.context(), HandModel::shadow().joint_limits(), |run_tag| {
        Simulation::for_episode(&run.episode, run_tag)
    })
}
