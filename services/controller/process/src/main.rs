//! `inhand-controller`: the controller process of one run (or, with `--play-commands`, the
//! player of a recorded episode's commands).

use inhand_controller_process::{CommandPlayer, ControllerStage};
use inhand_runtime::exit::{Classify, ExitKind};
use inhand_runtime::peer::PeerError;
use inhand_runtime::stage::ipc::run_stage;

#[derive(Debug, thiserror::Error)]
enum ControllerError {
    #[error(transparent)]
    Stage(#[from] PeerError),
    #[error(transparent)]
    Play(#[from] inhand_controller_process::PlayError),
}

impl Classify for ControllerError {
    fn exit_kind(&self) -> ExitKind {
        match self {
            ControllerError::Stage(e) => e.exit_kind(),
            ControllerError::Play(e) => e.exit_kind(),
        }
    }
}

fn main() -> std::process::ExitCode {
    inhand_runtime::exit::component_main(
        "inhand-controller",
        "The controller process of an inhand run: answers each sensed state with joint targets",
        |run| -> Result<(), ControllerError> {
            let mut stage = match &run.options.play_commands {
                Some(log) => ControllerStage::playing(CommandPlayer::from_log(log)?),
                None => ControllerStage::new(run),
            };
            inhand_runtime::with_service!(run.events(), S => run_stage::<S, _>(&run.context(), &mut stage))?;
            Ok(())
        },
    )
}
