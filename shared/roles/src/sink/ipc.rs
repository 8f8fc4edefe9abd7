//! The sink's role on iceoryx2: it builds the sink (its outputs exist before any peer
//! starts), then joins the run's streams until the episode's end.

use super::{Sink, SinkContext, SinkError, SinkPorts, SinkReport, drive};
use crate::lifecycle::{Role, RunContext, run_role};
use crate::peer::PeerError;
use crate::source::Pacing;
use iceoryx2::prelude::Service;
use inhand_frames::component::Component;
use inhand_frames::{FrameHeader, GroundTruth, JointCommand, RejectionReport, SimState};
use inhand_transport::TransportError;
use inhand_transport::port_set::PortSet;
use inhand_transport::transport::{RunNode, topic};

/// What a sink's episode left: the sink (to summarise), its report, and how it ended.
pub struct SinkRun<K: Sink> {
    pub sink: K,
    pub report: SinkReport,
    pub result: Result<(), SinkError<K::Error>>,
}

/// The sink's role: `build` makes the sink.
pub struct SinkRole<F>(pub F);

impl<S: Service, K: Sink, F: FnOnce() -> Result<K, K::Error>> Role<S> for SinkRole<F> {
    const COMPONENT: Component = Component::Recorder;
    type Built = K;
    type Output = SinkRun<K>;
    type Error = SinkError<K::Error>;

    fn build(self, _run_tag: u64) -> Result<K, Self::Error> {
        (self.0)().map_err(SinkError::Sink)
    }

    fn drive(
        mut sink: K,
        node: &RunNode<S>,
        ports: &PortSet<S>,
        context: &RunContext,
    ) -> Result<SinkRun<K>, Self::Error> {
        let opened = || -> Result<_, TransportError> {
            Ok(SinkPorts {
                truths: ports.inbox::<GroundTruth>(topic::GROUND_TRUTH)?,
                states: ports.inbox::<SimState>(topic::SIM_STATE)?,
                sensed: ports.inbox::<SimState>(topic::SENSED_STATE)?,
                commands: ports.inbox::<JointCommand>(topic::COMMAND)?,
                controller_rejections: ports.inbox::<RejectionReport>(topic::CONTROLLER_REJECTIONS)?,
                simulator_rejections: ports.inbox::<RejectionReport>(topic::SIMULATOR_REJECTIONS)?,
                acks: ports.outbox::<FrameHeader>(topic::RECORDER_ACK)?,
                waiter: &ports.wake,
            })
        };
        let sink_ports = opened().map_err(PeerError::from)?;
        let sink_context = SinkContext {
            run_tag: node.run_tag,
            patience: context.patience,
            sim: context.sim,
            realtime: matches!(context.pacing, Pacing::Realtime { .. }),
        };
        let mut report = SinkReport::default();
        let result = drive(&mut sink, &sink_ports, sink_context, &mut report);
        Ok(SinkRun { sink, report, result })
    }
}

/// Runs the sink of the run `context` names: builds it with `build`, says hello, then joins
/// the run's streams until the episode's end. `Err` only when it could not start.
pub fn run_sink<S: Service, K: Sink>(
    context: &RunContext,
    build: impl FnOnce() -> Result<K, K::Error>,
) -> Result<SinkRun<K>, SinkError<K::Error>> {
    run_role::<S, _>(context, SinkRole(build))
}
