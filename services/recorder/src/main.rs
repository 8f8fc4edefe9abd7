//! `inhand-recorder`: the recorder process of one run.

fn main() -> std::process::ExitCode {
    inhand_shared::exit::component_main(
        "inhand-recorder",
        "The recorder process of an inhand run: episode log, summary.json, trajectory plot",
        |run| inhand_recorder::run::<iceoryx2::prelude::ipc::Service>(run).map(|_| ()),
    )
}
