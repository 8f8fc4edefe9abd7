//! The controller as a component of a run: answers every sensed state with a command.

use crate::controller::Controller;
use iceoryx2::prelude::Service;
use inhand_shared::episode::{Episode, RunArgs};
use inhand_shared::frames::{JointCommand, Phase, SimState};
use inhand_shared::hand::HandModel;
use inhand_shared::transport::{Component, RunNode, TransportError, monotonic_ns, topic};

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ControllerError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error("inhand-controller: no sensed state from inhand-noise within {0} s: the noise injector stopped answering")]
    NoiseSilent(f64),
    #[error("inhand-controller: sensed state {seq} holds a non-finite value")]
    NonFinite { seq: u64 },
}

fn all_finite(state: &SimState) -> bool {
    let tips = state.fingertips.iter().flat_map(|t| t.location_palm_m.iter().copied().chain([t.force_n]));
    let pose = state.object_pose_palm.position_m.iter().chain(&state.object_pose_palm.orientation_xyzw).copied();
    state.joint_angles_rad.iter().copied().chain(tips).chain(pose).all(f64::is_finite)
}

/// Runs the controller until the episode's last state; returns the commands sent.
pub fn run<S: Service>(episode: &Episode, run: &RunArgs) -> Result<u64, ControllerError> {
    let node = RunNode::<S>::for_run(run, Component::Controller)?;
    let wake = node.wake(Component::Controller)?;
    let sensed = node.inbox::<SimState>(topic::SENSED_STATE)?;
    let commands = node.outbox::<JointCommand>(topic::COMMAND, &[Component::Simulator, Component::Recorder])?;
    node.doorbell(Component::Simulator)?.ring()?;
    let mut controller = Controller::new(
        HandModel::shadow(),
        episode.config.controller.clone(),
        episode.config.timing.clone(),
        episode.task,
    );
    let mut sent = 0;
    loop {
        let timeout = if sent == 0 { run.startup_timeout() } else { run.peer_timeout() };
        let done = wake.wait_until(timeout, || -> Result<Option<bool>, ControllerError> {
            let mut done = None;
            while let Some(state) = sensed.take()? {
                let received = monotonic_ns();
                if state.header.run_tag != node.run_tag {
                    continue;
                }
                if state.header.phase() == Some(Phase::Done) {
                    done = Some(true);
                    continue;
                }
                if !all_finite(&state) {
                    return Err(ControllerError::NonFinite { seq: state.header.seq });
                }
                let mut command = controller.step(&state);
                command.header.recv_time_ns = received;
                command.header.send_time_ns = monotonic_ns();
                // The simulator wakes the recorder when it takes the command.
                commands.send_waking(command, &[Component::Simulator])?;
                sent += 1;
                done.get_or_insert(false);
            }
            Ok(done)
        })?;
        match done {
            Some(true) => return Ok(sent),
            Some(false) => {}
            None => return Err(ControllerError::NoiseSilent(timeout.as_secs_f64())),
        }
    }
}
