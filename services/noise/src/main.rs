//! `inhand-noise`: the tactile-noise injector process of one run.

use inhand_noise::NoiseStage;
use inhand_runtime::stage::ipc::run_stage;

fn main() -> std::process::ExitCode {
    inhand_runtime::exit::component_main("inhand-noise", "The tactile-noise injector process of an inhand run", |run| {
        inhand_runtime::with_service!(run.events(), S => run_stage::<S, _>(&run.context(), &mut NoiseStage::new(run)))
            .map(|_| ())
    })
}
