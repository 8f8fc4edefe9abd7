//! `inhand-noise`: the tactile-noise injector process of one run.

fn main() -> std::process::ExitCode {
    inhand_shared::episode::component_main(
        "inhand-noise",
        "The tactile-noise injector process of an inhand run",
        |episode, run| {
            inhand_services::noise::run::<iceoryx2::prelude::ipc::Service>(episode, run)?;
            Ok(())
        },
    )
}
