//! `inhand-sim-rapier`: the rapier3d simulator process of one run.

fn main() -> std::process::ExitCode {
    inhand_shared::episode::component_main(
        "inhand-sim-rapier",
        "The rapier3d simulator process of an inhand run: publishes states, steps on each command",
        |episode, run| {
            let report = inhand_sim_rapier::process::run::<iceoryx2::prelude::ipc::Service>(episode, run)?;
            tracing::info!(cycles = report.cycles, "episode done");
            Ok(())
        },
    )
}
