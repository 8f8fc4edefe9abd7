//! `inhand-controller`: the controller process of one run.

fn main() -> std::process::ExitCode {
    inhand_shared::episode::component_main(
        "inhand-controller",
        "The controller process of an inhand run: answers each sensed state with joint targets",
        |episode, run| {
            inhand_services::controller_process::run::<iceoryx2::prelude::ipc::Service>(episode, run)?;
            Ok(())
        },
    )
}
