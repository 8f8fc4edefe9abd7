//! `inhand-sim-mujoco`: the MuJoCo simulator process of one run.

use std::process::ExitCode;

#[cfg(feature = "mujoco")]
fn main() -> ExitCode {
    if std::env::args().nth(1).as_deref() == Some(inhand_sim_mujoco::VERSION_FLAG) {
        println!("{}", inhand_sim_mujoco::mujoco_version());
        return ExitCode::SUCCESS;
    }
    inhand_runtime::exit::component_main(
        "inhand-sim-mujoco",
        "The MuJoCo simulator process of an inhand run: publishes states, steps on each command",
        |run| {
            let report = inhand_runtime::with_service!(run.events(), S => inhand_sim_mujoco::process::run::<S>(run))?;
            tracing::info!(cycles = report.cycles, "episode done");
            Ok::<(), inhand_sim_mujoco::process::SimProcessError>(())
        },
    )
}

#[cfg(not(feature = "mujoco"))]
fn main() -> ExitCode {
    eprintln!("{}", inhand_sim_mujoco::NOT_BUILT);
    ExitCode::from(2)
}
