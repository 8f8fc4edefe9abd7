//! The controller as a component of a run: answers every sensed state with a command.

use crate::controller::Controller;
use crate::controller::guard::GuardedController;
use iceoryx2::prelude::Service;
use inhand_shared::episode::{Episode, Fault, RunArgs};
use inhand_shared::frames::{JointCommand, Phase, SimState};
use inhand_shared::hand::HandModel;
use inhand_shared::transport::{Component, RunNode, TransportError, monotonic_ns, topic};
use inhand_shared::validate::{RejectCounts, Rejection, Sequence, check_state};

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ControllerError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error("inhand-controller: no sensed state from inhand-noise within {0} s: the noise injector stopped answering")]
    NoiseSilent(f64),
}

/// Runs the controller until the episode's last state; returns the commands sent.
pub fn run<S: Service>(episode: &Episode, run: &RunArgs) -> Result<u64, ControllerError> {
    let node = RunNode::<S>::for_run(run, Component::Controller)?;
    let wake = node.wake(Component::Controller)?;
    let sensed = node.inbox::<SimState>(topic::SENSED_STATE)?;
    let commands = node.outbox::<JointCommand>(topic::COMMAND, &[Component::Simulator, Component::Recorder])?;
    node.doorbell(Component::Simulator)?.ring()?;
    let hand = HandModel::shadow();
    let controller =
        Controller::new(hand.clone(), episode.config.controller.clone(), episode.config.timing.clone(), episode.task);
    let mut controller = GuardedController::new(controller, &hand, episode.config.controller.max_target_step_rad);
    let mut sequence = Sequence::default();
    let mut rejected = RejectCounts::default();
    let mut sent = 0;
    let finished = loop {
        let timeout = if sent == 0 { run.startup_timeout() } else { run.peer_timeout() };
        let done = wake.wait_until(timeout, || -> Result<Option<bool>, ControllerError> {
            let mut done = None;
            while let Some(state) = sensed.take()? {
                let received = monotonic_ns();
                if state.header.run_tag != node.run_tag {
                    rejected.add(Rejection::OtherRun);
                    continue;
                }
                match sequence.accept(state.header.seq) {
                    Ok(skipped) => rejected.gaps += skipped,
                    Err(rejection) => {
                        rejected.add(rejection);
                        continue;
                    }
                }
                if state.header.phase() == Some(Phase::Done) {
                    done = Some(true);
                    continue;
                }
                // A corrupt state is never acted on: the last targets are held for its cycle.
                let command = match check_state(&state) {
                    Ok(()) => Some(controller.step(&state)),
                    Err(rejection) => {
                        rejected.add(rejection);
                        controller.hold(&state.header)
                    }
                };
                let Some(mut command) = command else { continue };
                inject_fault(run, &mut command);
                command.header.recv_time_ns = received;
                command.header.send_time_ns = monotonic_ns();
                // The simulator wakes the recorder when it takes the command.
                commands.send_waking(command, &[Component::Simulator])?;
                sent += 1;
                done.get_or_insert(false);
            }
            Ok(done)
        });
        match done {
            Ok(Some(true)) => break Ok(sent),
            Ok(Some(false)) => {}
            Ok(None) => break Err(ControllerError::NoiseSilent(timeout.as_secs_f64())),
            Err(e) => break Err(e),
        }
    };
    if let Err(e) = rejected.write(&run.out, "controller") {
        tracing::warn!("inhand-controller: could not write its rejection counts: {e}");
    }
    finished
}

/// `--inject-fault nan-command | out-of-range-command`: a rogue controller, past the guard.
fn inject_fault(run: &RunArgs, command: &mut JointCommand) {
    let seq = command.header.seq;
    if run.inject(Fault::NanCommand, seq) {
        command.target_joint_angles_rad[7] = f64::NAN;
    }
    if run.inject(Fault::OutOfRangeCommand, seq) {
        command.target_joint_angles_rad[7] = 3.0;
    }
}
