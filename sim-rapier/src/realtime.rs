//! Real-time stepping (`--realtime`): step `k` starts at wall-clock tick `t₀ + k·period`, with
//! the command answering state `k − 1` if it came in time, else with the latest command there
//! is — what a real hand would do. The simulator never waits for a peer between ticks; the
//! ground truth carries the counts (late commands, stale steps, deadline misses) and each
//! step's lateness, for the recorder's summary.

use crate::process::{CommandFilter, Ports, SimProcessError, SimReport, drain_acks, holding, wait_for_last_ack};
use iceoryx2::prelude::Service;
use inhand_frames::{JointCommand, Phase};
use inhand_runtime::stage::ipc::send_rejections;
use inhand_runtime::transport::monotonic_ns;
use inhand_runtime::{Component, Run};

/// Steps between two looks for dead peers (listing the nodes takes some 100 µs).
const DEAD_PEER_CHECK_STEPS: u64 = 200;
use std::time::Instant;

/// What real-time stepping has counted so far.
#[derive(Debug, Clone, Copy, Default)]
struct Counts {
    late_commands: u32,
    stale_steps: u32,
    deadline_misses: u32,
}

pub(crate) fn run<S: Service>(
    ports: Ports<S>,
    run: &Run,
    filter: &mut CommandFilter,
) -> Result<SimReport, SimProcessError> {
    let Ports { node, wake, commands, acks, truths, states, rejections, recorder, mut sim } = ports;
    let period = run.period();
    // Sleeps end up to 50 µs late by default ("timer slack"); a real-time loop wants them exact.
    // SAFETY: prctl(PR_SET_TIMERSLACK) only changes this thread's timer slack.
    unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong) };
    let fifo = real_time_priority();
    tracing::info!(
        "real-time stepping at {} Hz, {}",
        run.options.rate,
        if fifo { "SCHED_FIFO" } else { "normal scheduling (no permission for SCHED_FIFO)" }
    );
    let start = Instant::now();
    let mut counts = Counts::default();
    let mut report = SimReport::default();
    let mut acked = None;
    let mut latest: Option<JointCommand> = None;
    let mut last_heard = Instant::now();
    // How late after its tick the step that led to the current state started.
    let mut lateness = std::time::Duration::ZERO;
    loop {
        let seq = sim.seq();
        let tick = start + period.mul_f64(seq as f64);
        let (mut state, mut truth) = sim.observe();
        let done = state.header.phase() == Some(Phase::Done);
        if done {
            send_rejections(&rejections, node.run_tag, &filter.counts)?;
        }
        truth.late_commands = counts.late_commands;
        truth.stale_steps = counts.stale_steps;
        truth.deadline_misses = counts.deadline_misses;
        truth.step_lateness_ns = lateness.as_nanos() as u64;
        truth.header.send_time_ns = monotonic_ns();
        // The recorder is woken once the cycle's command is in (below); only the last state,
        // which no command answers, wakes it.
        let last = if done { &[Component::Recorder][..] } else { &[] };
        truths.send_waking(truth, last)?;
        // Stamped last, so the hop to the noise injector counts only that frame's delivery.
        state.header.send_time_ns = monotonic_ns();
        states.send_waking(state, &[Component::Noise])?;
        if done {
            // The recorder's acknowledgement of the last cycle means the log is complete.
            wait_for_last_ack(&wake, &acks, node.run_tag, &mut acked, seq, run).ok_or(
                SimProcessError::PeerSilent {
                    what: "recorder acknowledgement",
                    seq,
                    seconds: run.peer_timeout().as_secs_f64(),
                    who: Component::Recorder.process_name(run.sim()),
                },
            )??;
            report.cycles = seq;
            return Ok(report);
        }

        // Sleep to the next tick (commands wait in the subscriber's buffer meanwhile; a
        // listener's timed wait overshot by milliseconds), then take every command: the one
        // answering this state is on time.
        let next_tick = tick + period;
        let left = next_tick.saturating_duration_since(Instant::now());
        if run.options.spin {
            while Instant::now() < next_tick {
                std::hint::spin_loop();
            }
        } else if !left.is_zero() {
            std::thread::sleep(left);
        }
        lateness = Instant::now().saturating_duration_since(next_tick);
        if lateness >= period {
            counts.deadline_misses += 1;
        }
        wake.drain()?;
        drain_acks(&acks, node.run_tag, &mut acked)?;
        let mut answered = false;
        while let Some(command) = commands.take()? {
            // Another run's is dropped; a corrupt one is counted and never becomes the latest.
            let Some(verdict) = filter.admit(&command, node.run_tag, None) else { continue };
            last_heard = Instant::now();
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
            wake.fail_if_a_peer_died()?;
        }
        if last_heard.elapsed() > run.peer_timeout() {
            return Err(SimProcessError::PeerSilent {
                what: "command",
                seq,
                seconds: run.peer_timeout().as_secs_f64(),
                who: Component::Controller.process_name(run.sim()),
            });
        }
        if !answered {
            counts.stale_steps += 1;
        }
        // Before any command arrived the hand holds where it is.
        let command = latest.unwrap_or_else(|| holding(state.header, state.joint_angles_rad, &state));
        recorder.ring()?;
        sim.advance(&command);
    }
}

/// Asks for the SCHED_FIFO real-time policy, as a real hand's control loop would run: the
/// other three processes then cannot hold the simulator off its tick. Needs CAP_SYS_NICE (or
/// an rtprio limit); without it the loop runs at normal priority. Returns whether it was granted.
fn real_time_priority() -> bool {
    let param = libc::sched_param { sched_priority: 10 };
    // SAFETY: sched_setscheduler on this thread (pid 0) with a valid parameter.
    unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) == 0 }
}
