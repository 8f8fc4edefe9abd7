//! The source's role on iceoryx2: it builds its source (the scene) while the peers start,
//! then drives it in lockstep or real time until the recorder has the last cycle.

use super::{Pacing, Source, SourceContext, SourcePorts, SourceReport, drive};
use crate::lifecycle::{Role, RunContext, run_role};
use crate::peer::PeerError;
use iceoryx2::prelude::Service;
use inhand_frames::component::Component;
use inhand_frames::{FrameHeader, GroundTruth, JOINTS, JointCommand, RejectionReport, SimState};
use inhand_transport::port_set::PortSet;
use inhand_transport::transport::{RunNode, topic};

/// Why a source stopped: its peers, or building what it steps.
#[derive(Debug, thiserror::Error)]
pub enum SourceError<E> {
    #[error(transparent)]
    Peer(#[from] PeerError),
    #[error(transparent)]
    Build(E),
}

impl<E> inhand_protocol::Classify for SourceError<E> {
    fn exit_kind(&self) -> inhand_protocol::ExitKind {
        match self {
            SourceError::Peer(e) => e.exit_kind(),
            // Building the scene failed on a validated episode: a fault of inhand's.
            SourceError::Build(_) => inhand_protocol::ExitKind::Internal,
        }
    }
}

/// The source's role: `build` makes the source from the run's tag; `limits` bound the
/// commands its filter lets through.
pub struct SourceRole<F> {
    pub build: F,
    pub limits: [(f64, f64); JOINTS],
}

impl<S: Service, Src: Source, E, F: FnOnce(u64) -> Result<Src, E>> Role<S> for SourceRole<F> {
    const COMPONENT: Component = Component::Simulator;
    type Built = (Src, [(f64, f64); JOINTS]);
    type Output = SourceReport;
    type Error = SourceError<E>;

    fn build(self, run_tag: u64) -> Result<Self::Built, Self::Error> {
        Ok(((self.build)(run_tag).map_err(SourceError::Build)?, self.limits))
    }

    fn drive(
        (mut source, limits): Self::Built,
        node: &RunNode<S>,
        ports: &PortSet<S>,
        context: &RunContext,
    ) -> Result<SourceReport, Self::Error> {
        let opened = || -> Result<_, inhand_transport::TransportError> {
            Ok((
                ports.inbox::<JointCommand>(topic::COMMAND)?,
                ports.inbox::<FrameHeader>(topic::RECORDER_ACK)?,
                ports.outbox::<SimState>(topic::SIM_STATE)?,
                ports.outbox::<GroundTruth>(topic::GROUND_TRUTH)?,
                ports.outbox::<RejectionReport>(topic::SIMULATOR_REJECTIONS)?,
                node.doorbell(Component::Recorder)?,
            ))
        };
        let (commands, acks, states, truths, rejections, recorder) = opened().map_err(PeerError::from)?;
        if let Pacing::Realtime { period, .. } = context.pacing {
            realtime_scheduling(period);
        }
        let source_context = SourceContext {
            run_tag: node.run_tag,
            peer_timeout: context.patience.peer,
            sim: context.sim,
            pacing: context.pacing,
        };
        let ports =
            SourcePorts { commands, acks, states, truths, rejections, recorder: &recorder, waiter: &ports.wake };
        let mut report = SourceReport::default();
        drive(&mut source, &ports, source_context, limits, &mut report)?;
        Ok(report)
    }
}

/// Runs the source of the run `context` names: builds it with `build` (given the run's tag)
/// while the peers start, waits for every peer, then drives it until the recorder has the
/// last cycle.
pub fn run_source<S: Service, Src: Source, E>(
    context: &RunContext,
    limits: [(f64, f64); JOINTS],
    build: impl FnOnce(u64) -> Result<Src, E>,
) -> Result<SourceReport, SourceError<E>> {
    run_role::<S, _>(context, SourceRole { build, limits })
}

/// Real time as a real hand's loop runs: exact sleeps, and SCHED_FIFO when permitted (the
/// other three processes then cannot hold the source off its tick; needs CAP_SYS_NICE or an
/// rtprio limit, else it runs at normal priority).
fn realtime_scheduling(period: std::time::Duration) {
    // Sleeps end up to 50 µs late by default ("timer slack"); a real-time loop wants them exact.
    // SAFETY: prctl(PR_SET_TIMERSLACK) only changes this thread's timer slack.
    unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong) };
    let param = libc::sched_param { sched_priority: 10 };
    // SAFETY: sched_setscheduler on this thread (pid 0) with a valid parameter.
    let fifo = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) == 0 };
    tracing::info!(
        "real-time stepping at {:.0} Hz, {}",
        1.0 / period.as_secs_f64(),
        if fifo { "SCHED_FIFO" } else { "normal scheduling (no permission for SCHED_FIFO)" }
    );
}
