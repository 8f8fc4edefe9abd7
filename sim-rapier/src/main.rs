//! `inhand-sim-rapier`: the rapier3d simulator process of one run.

fn main() -> std::process::ExitCode {
    inhand_runtime::exit::component_main(
        "inhand-sim-rapier",
        "The rapier3d simulator process of an inhand run: publishes states, steps on each command",
        |run| {
            let report = inhand_runtime::with_service!(run.events(), S => inhand_sim_rapier::process::run::<S>(run))?;
            tracing::info!(cycles = report.cycles, "episode done");
            Ok::<(), inhand_sim_rapier::process::SimProcessError>(())
        },
    )
}
