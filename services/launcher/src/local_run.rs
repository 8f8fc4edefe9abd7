//! A whole run in one process: each component in its own thread on iceoryx2's `local`
//! service type — the same component code `inhand run` starts as processes. The episode
//! benchmark sets it beside the processes, and a test checks that both give the same summary.

use iceoryx2::prelude::local;
use inhand_controller_process::ControllerStage;
use inhand_noise::NoiseStage;
use inhand_recorder::Summary;
use inhand_runtime::Run;
use inhand_runtime::stage::ipc::run_stage;

/// Runs one episode with the four components as threads of this process.
pub fn run_local(run: &Run) -> anyhow::Result<Summary> {
    std::thread::scope(|scope| {
        let sim = scope.spawn(|| inhand_sim_rapier::process::run::<local::Service>(run));
        let noise = scope.spawn(|| run_stage::<local::Service, _>(&run.context(), &mut NoiseStage::new(run)));
        let controller = scope.spawn(|| run_stage::<local::Service, _>(&run.context(), &mut ControllerStage::new(run)));
        let recorder = scope.spawn(|| inhand_recorder::run::<local::Service>(run));
        let joined = |name: &str| anyhow::anyhow!("the {name} thread panicked");
        sim.join().map_err(|_| joined("simulator"))??;
        noise.join().map_err(|_| joined("noise"))??;
        controller.join().map_err(|_| joined("controller"))??;
        Ok(recorder.join().map_err(|_| joined("recorder"))??)
    })
}
