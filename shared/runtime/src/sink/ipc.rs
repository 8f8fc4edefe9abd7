//! A sink on iceoryx2: its node and ports in a run (subscribers before its publisher), the
//! sink built, the start-up hello, then its loop.

use super::{Sink, SinkContext, SinkError, SinkPorts, SinkReport, drive};
use crate::peer::{PeerError, announce};
use crate::run::Run;
use crate::topology::stream;
use crate::transport::{RunNode, TransportError, topic};
use iceoryx2::prelude::Service;
use inhand_frames::component::Component;
use inhand_frames::{FrameHeader, GroundTruth, JointCommand, RejectionReport, SimState};

/// What a sink's episode left: the sink (to summarise), its report, and how it ended.
pub struct SinkRun<K: Sink> {
    pub sink: K,
    pub report: SinkReport,
    pub result: Result<(), SinkError<K::Error>>,
}

/// Runs the sink of `run`: opens its ports, builds the sink with `build` (its outputs exist
/// before any peer starts), says hello, then joins the run's streams until the episode's end.
/// `Err` only when it could not start.
pub fn run_sink<S: Service, K: Sink>(
    run: &Run,
    build: impl FnOnce() -> Result<K, K::Error>,
) -> Result<SinkRun<K>, SinkError<K::Error>> {
    let opened = || -> Result<_, TransportError> {
        let node = RunNode::<S>::for_run(run, Component::Recorder)?;
        let wake = node.wake(Component::Recorder)?;
        let truths = node.inbox::<GroundTruth>(topic::GROUND_TRUTH)?;
        let states = node.inbox::<SimState>(topic::SIM_STATE)?;
        let sensed = node.inbox::<SimState>(topic::SENSED_STATE)?;
        let commands = node.inbox::<JointCommand>(topic::COMMAND)?;
        let controller = node.inbox::<RejectionReport>(topic::CONTROLLER_REJECTIONS)?;
        let simulator = node.inbox::<RejectionReport>(topic::SIMULATOR_REJECTIONS)?;
        let acks =
            node.outbox::<FrameHeader>(topic::RECORDER_ACK, &stream(topic::RECORDER_ACK).consumer_components())?;
        Ok((node, wake, truths, states, sensed, commands, controller, simulator, acks))
    };
    let (node, wake, truths, states, sensed, commands, controller, simulator, acks) =
        opened().map_err(PeerError::from)?;
    let mut sink = build().map_err(SinkError::Sink)?;
    announce(&node).map_err(PeerError::from)?;
    let ports = SinkPorts {
        truths: &truths,
        states: &states,
        sensed: &sensed,
        commands: &commands,
        controller_rejections: &controller,
        simulator_rejections: &simulator,
        acks: &acks,
        waiter: &wake,
    };
    let context = SinkContext {
        run_tag: node.run_tag,
        patience: crate::stage::ipc::patience(run),
        sim: run.sim(),
        realtime: run.options.realtime,
    };
    let mut report = SinkReport::default();
    let result = drive(&mut sink, &ports, context, &mut report);
    Ok(SinkRun { sink, report, result })
}
