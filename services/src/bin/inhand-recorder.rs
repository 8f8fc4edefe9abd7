//! `inhand-recorder`: the recorder process of one run.

fn main() -> std::process::ExitCode {
    inhand_shared::episode::component_main(
        "inhand-recorder",
        "The recorder process of an inhand run: episode log, summary.json, trajectory plot",
        |episode, run| {
            inhand_services::recorder::run::<iceoryx2::prelude::ipc::Service>(episode, run, run.sim.name())?;
            Ok(())
        },
    )
}
