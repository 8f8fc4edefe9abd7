//! Real-time pacing (`--realtime`): step `k` starts at wall-clock tick `t₀ + k·period`, with
//! the command answering state `k − 1` if it came in time, else with the latest command there
//! is — what a real hand would do. The source never waits for a peer between ticks; the
//! ground truth carries the counts (late commands, stale steps, deadline misses) and each
//! step's lateness, for the recorder's summary.

use super::{Episode, Source, SourceReport, drain_acks, holding, publish_step, wait_for_last_ack};
use crate::peer::{PeerError, silent, waiting_for};
use inhand_frames::JointCommand;
use inhand_frames::component::Component;
use std::time::Duration;

/// Steps between two looks for dead peers (listing the nodes takes some 100 µs).
const DEAD_PEER_CHECK_STEPS: u64 = 200;

/// What real-time stepping has counted so far.
#[derive(Debug, Clone, Copy, Default)]
struct Counts {
    late_commands: u32,
    stale_steps: u32,
    deadline_misses: u32,
}

pub(super) fn run(
    source: &mut dyn Source,
    episode: &mut Episode,
    report: &mut SourceReport,
    period: Duration,
    spin: bool,
) -> Result<(), PeerError> {
    let Episode { ports, context, wakes, filter } = episode;
    let context = *context;
    let waiter = ports.waiter;
    let start = waiter.now();
    let mut counts = Counts::default();
    let mut acked = None;
    let mut latest: Option<JointCommand> = None;
    let mut last_heard = waiter.now();
    // How late after its tick the step that led to the current state started.
    let mut lateness = Duration::ZERO;
    loop {
        let (state, mut truth) = source.observe();
        super::fault_of(source)?;
        let seq = state.header.seq;
        let tick = start + period.mul_f64(seq as f64);
        truth.late_commands = counts.late_commands;
        truth.stale_steps = counts.stale_steps;
        truth.deadline_misses = counts.deadline_misses;
        truth.step_lateness_ns = lateness.as_nanos() as u64;
        let done = publish_step(ports, &context, wakes, filter, state, truth)?;
        report.cycles = seq;
        if done {
            return wait_for_last_ack(ports, &context, &mut acked, seq);
        }

        // Sleep to the next tick (commands wait in the subscriber's buffer meanwhile; a
        // listener's timed wait overshot by milliseconds), then take every command: the one
        // answering this state is on time.
        let next_tick = tick + period;
        waiter.sleep_until(next_tick, spin);
        lateness = waiter.now().saturating_duration_since(next_tick);
        if lateness >= period {
            counts.deadline_misses += 1;
        }
        let waiting = || waiting_for("command", seq);
        waiter.drain().map_err(waiting())?;
        drain_acks(ports.acks, context.run_tag, &mut acked).map_err(waiting())?;
        let mut answered = false;
        while let Some(command) = ports.commands.take().map_err(waiting())? {
            // Another run's is dropped; a corrupt one is counted and never becomes the latest.
            let Some(verdict) = filter.admit(&command, context.run_tag, None) else { continue };
            last_heard = waiter.now();
            if verdict.is_err() {
                continue;
            }
            if command.header.seq < seq {
                counts.late_commands += 1;
            }
            if latest.is_none_or(|l| command.header.seq > l.header.seq) {
                latest = Some(command);
            }
            answered |= command.header.seq == seq;
        }
        // Nothing here waits for a peer: look for dead ones every so many steps.
        if seq.is_multiple_of(DEAD_PEER_CHECK_STEPS) {
            waiter.check_peers().map_err(waiting())?;
        }
        if waiter.now().duration_since(last_heard) > context.peer_timeout {
            return Err(silent("command", seq, context.peer_timeout, Component::Controller.process_name(context.sim)));
        }
        if !answered {
            counts.stale_steps += 1;
        }
        // Before any command arrived the hand holds where it is.
        let command = latest.unwrap_or_else(|| holding(state.header, state.joint_angles_rad, &state));
        ports.recorder.ring()?;
        source.advance(&command);
    }
}
