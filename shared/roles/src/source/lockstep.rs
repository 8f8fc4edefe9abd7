//! Lockstep: publish state `k`, wait for the command answering it (and for the recorder to be
//! no more than [`RECORDER_LAG`] cycles behind), ring the recorder after every
//! [`RECORDER_BATCH`]-th command, step. At the last state, wait for the recorder's
//! acknowledgement of it: the log is then complete.

use super::{
    Episode, RECORDER_BATCH, RECORDER_LAG, Source, SourceReport, drain_acks, holding, publish_step, wait_for_last_ack,
};
use crate::peer::{PeerError, silent, waiting_for};
use inhand_frames::JointCommand;
use inhand_frames::component::Component;
use inhand_transport::ports::{TransportError, wait_until};

pub(super) fn run(source: &mut dyn Source, episode: &mut Episode, report: &mut SourceReport) -> Result<(), PeerError> {
    let Episode { ports, context, wakes, filter } = episode;
    let context = *context;
    let run_tag = context.run_tag;
    let mut acked: Option<u64> = None;
    let mut command_received_ns = 0;
    // The targets last applied: what a corrupt command is answered with.
    let mut applied = source.observe().0.joint_angles_rad;
    loop {
        let (mut state, mut truth) = source.observe();
        super::fault_of(source)?;
        state.header.recv_time_ns = command_received_ns;
        truth.header.recv_time_ns = command_received_ns;
        let done = publish_step(ports, &context, wakes, filter, state, truth)?;
        let seq = state.header.seq;
        report.cycles = seq;
        if done {
            return wait_for_last_ack(ports, &context, &mut acked, seq);
        }
        let mut answer: Option<JointCommand> = None;
        let command =
            wait_until(ports.waiter, context.peer_timeout, || -> Result<Option<JointCommand>, TransportError> {
                while let Some(c) = ports.commands.take()? {
                    // Stamped as taken, as every stage stamps its input: the hop is the delivery.
                    let received = ports.waiter.stamp_ns();
                    // Another run's or another cycle's command is counted by the filter and dropped.
                    if let Some(verdict) = filter.admit(&c, run_tag, Some(seq)) {
                        command_received_ns = received;
                        // A corrupt answer holds the joints where they were last sent.
                        answer = Some(if verdict.is_ok() { c } else { holding(c.header, applied, &state) });
                    }
                }
                // Lockstep with the recorder too: it may trail by a batch or two, never more. Its
                // acknowledgements (one a batch) are read only when it might be too far behind.
                let recorder_close =
                    |acked: Option<u64>| seq < RECORDER_LAG || acked.is_some_and(|a| a + RECORDER_LAG >= seq);
                if !recorder_close(acked) {
                    drain_acks(ports.acks, run_tag, &mut acked)?;
                }
                Ok(answer.filter(|_| recorder_close(acked)))
            })
            .map_err(waiting_for(if answer.is_none() { "command" } else { "recorder acknowledgement" }, seq))?;
        // Without a command the controller (or the noise injector before it) stopped; with
        // one, the recorder fell behind.
        let command = command.ok_or_else(|| match answer {
            None => silent("command", seq, context.peer_timeout, Component::Controller.process_name(context.sim)),
            Some(_) => silent(
                "recorder acknowledgement",
                seq,
                context.peer_timeout,
                Component::Recorder.process_name(context.sim),
            ),
        })?;
        if seq % RECORDER_BATCH == RECORDER_BATCH - 1 {
            ports.recorder.ring()?;
        }
        applied = command.target_joint_angles_rad;
        source.advance(&command);
    }
}
