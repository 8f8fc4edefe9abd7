//! A source on iceoryx2: its node and ports in a run, the start-up handshake, then its loop.

use super::{Pacing, Source, SourceContext, SourcePorts, SourceReport, drive};
use crate::peer::{PeerError, await_peers};
use crate::run::Run;
use crate::topology::stream;
use crate::transport::{RunNode, topic};
use iceoryx2::prelude::Service;
use inhand_frames::component::Component;
use inhand_frames::{FrameHeader, GroundTruth, JOINTS, JointCommand, RejectionReport, SimState};

/// Why a source stopped: its peers, or building what it steps.
#[derive(Debug, thiserror::Error)]
pub enum SourceError<E> {
    #[error(transparent)]
    Peer(#[from] PeerError),
    #[error(transparent)]
    Build(E),
}

/// Runs the source of `run`: opens its ports (inputs first), builds the source with `build`
/// (given the run's tag) while the peers start, waits for every peer, then drives it in
/// lockstep or real time until the recorder has the last cycle.
pub fn run_source<S: Service, Src: Source, E>(
    run: &Run,
    limits: [(f64, f64); JOINTS],
    build: impl FnOnce(u64) -> Result<Src, E>,
) -> Result<SourceReport, SourceError<E>> {
    let node = RunNode::<S>::for_run(run, Component::Simulator).map_err(PeerError::from)?;
    let opened = || -> Result<_, crate::transport::TransportError> {
        let wake = node.wake(Component::Simulator)?;
        let commands = node.inbox::<JointCommand>(topic::COMMAND)?;
        let acks = node.inbox::<FrameHeader>(topic::RECORDER_ACK)?;
        let consumers = |t| stream(t).consumer_components();
        let truths = node.outbox::<GroundTruth>(topic::GROUND_TRUTH, &consumers(topic::GROUND_TRUTH))?;
        let rejections =
            node.outbox::<RejectionReport>(topic::SIMULATOR_REJECTIONS, &consumers(topic::SIMULATOR_REJECTIONS))?;
        let states = node.outbox::<SimState>(topic::SIM_STATE, &consumers(topic::SIM_STATE))?;
        Ok((wake, commands, acks, truths, rejections, states))
    };
    let (wake, commands, acks, truths, rejections, states) = opened().map_err(PeerError::from)?;
    let mut source = build(node.run_tag).map_err(SourceError::Build)?;
    await_peers(&node, &wake, run.startup_timeout(), run.sim())?;
    let recorder = node.doorbell(Component::Recorder).map_err(PeerError::from)?;
    crate::placement::settle();

    let pacing = if run.options.realtime {
        realtime_scheduling(run);
        Pacing::Realtime { period: run.period(), spin: run.options.spin }
    } else {
        Pacing::Lockstep
    };
    let context = SourceContext { run_tag: node.run_tag, peer_timeout: run.peer_timeout(), sim: run.sim(), pacing };
    let ports = SourcePorts {
        commands: &commands,
        acks: &acks,
        states: &states,
        truths: &truths,
        rejections: &rejections,
        recorder: &recorder,
        waiter: &wake,
    };
    let mut report = SourceReport::default();
    drive(&mut source, &ports, context, limits, &mut report)?;
    Ok(report)
}

/// Real time as a real hand's loop runs: exact sleeps, and SCHED_FIFO when permitted (the
/// other three processes then cannot hold the source off its tick; needs CAP_SYS_NICE or an
/// rtprio limit, else it runs at normal priority).
fn realtime_scheduling(run: &Run) {
    // Sleeps end up to 50 µs late by default ("timer slack"); a real-time loop wants them exact.
    // SAFETY: prctl(PR_SET_TIMERSLACK) only changes this thread's timer slack.
    unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong) };
    let param = libc::sched_param { sched_priority: 10 };
    // SAFETY: sched_setscheduler on this thread (pid 0) with a valid parameter.
    let fifo = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) == 0 };
    tracing::info!(
        "real-time stepping at {} Hz, {}",
        run.options.rate,
        if fifo { "SCHED_FIFO" } else { "normal scheduling (no permission for SCHED_FIFO)" }
    );
}
