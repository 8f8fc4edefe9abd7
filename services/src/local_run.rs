//! A whole run in one process: each component in its own thread on iceoryx2's `local`
//! service type — the same component code `inhand run` starts as processes. For tests and
//! sweeps.

use crate::recorder::summary::Summary;
use iceoryx2::prelude::local;
use inhand_shared::episode::{Episode, RunArgs};

/// Runs one episode with the four components as threads of this process.
pub fn run_local(episode: &Episode, run: &RunArgs) -> anyhow::Result<Summary> {
    let started = std::time::Instant::now();
    std::thread::scope(|scope| {
        let sim = scope.spawn(|| inhand_sim_rapier::process::run::<local::Service>(episode, run));
        let noise = scope.spawn(|| crate::noise::run::<local::Service>(episode, run));
        let controller = scope.spawn(|| crate::controller_process::run::<local::Service>(episode, run));
        let recorder = scope.spawn(|| crate::recorder::run::<local::Service>(episode, run, "rapier"));
        let joined = |name: &str| anyhow::anyhow!("the {name} thread panicked");
        sim.join().map_err(|_| joined("simulator"))??;
        noise.join().map_err(|_| joined("noise"))??;
        controller.join().map_err(|_| joined("controller"))??;
        let mut summary = recorder.join().map_err(|_| joined("recorder"))??;
        summary.wall_s = started.elapsed().as_secs_f64();
        summary.attach_component_counts(&run.out);
        Ok(summary)
    })
}
