//! `inhand-controller`: the controller process of one run.

fn main() -> std::process::ExitCode {
    inhand_shared::episode::component_main("inhand-controller", |episode, run| {
        inhand_services::controller_process::run::<iceoryx2::prelude::ipc::Service>(episode, run)?;
        Ok(())
    })
}
