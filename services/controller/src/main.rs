//! `inhand-controller`: the controller process of one run.

use inhand_controller::ControllerStage;
use inhand_shared::runtime::ipc::run_stage;

fn main() -> std::process::ExitCode {
    inhand_shared::exit::component_main(
        "inhand-controller",
        "The controller process of an inhand run: answers each sensed state with joint targets",
        |run| run_stage::<iceoryx2::prelude::ipc::Service, _>(run, &mut ControllerStage::new(run)).map(|_| ()),
    )
}
