//! `inhand-recorder`: the recorder process of one run.

fn main() -> std::process::ExitCode {
    inhand_runtime::exit::component_main(
        "inhand-recorder",
        "The recorder process of an inhand run: episode log, summary.json, trajectory plot",
        |run| inhand_runtime::with_service!(run.events(), S => inhand_recorder::run::<S>(run)).map(|_| ()),
    )
}
