//! `inhand-noise`: the tactile-noise injector process of one run.

use inhand_noise::NoiseStage;
use inhand_shared::runtime::ipc::run_stage;

fn main() -> std::process::ExitCode {
    inhand_shared::exit::component_main("inhand-noise", "The tactile-noise injector process of an inhand run", |run| {
        run_stage::<iceoryx2::prelude::ipc::Service, _>(run, &mut NoiseStage::new(run)).map(|_| ())
    })
}
