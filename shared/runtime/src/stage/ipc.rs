//! The runtime on iceoryx2: a stage's node, ports and wake-up in a run, and the rejection
//! report it sends the recorder. Generic over the service type: `ipc::Service` between
//! processes, `local::Service` between the threads of one process.

use super::{Patience, Stage, StageContext, StageReport, drive};
use crate::peer::PeerError;
use crate::ports::send_rejections;
use crate::run::Run;
use crate::transport::{RunNode, monotonic_ns};
use iceoryx2::prelude::Service;
use inhand_frames::RejectionReport;

/// The patience of every component of `run`.
pub fn patience(run: &Run) -> Patience {
    Patience { startup: run.startup_timeout(), peer: run.peer_timeout() }
}

/// Runs `stage` as its component of `run` until the episode's last input: opens the node, its
/// input before its output (a publisher means its owner is ready), rings the simulator, then
/// drives the stage. The controller's rejection counts go to the recorder at the end.
pub fn run_stage<S: Service, St: Stage>(run: &Run, stage: &mut St) -> Result<StageReport, PeerError>
where
    St::Input: iceoryx2::prelude::ZeroCopySend,
    St::Output: iceoryx2::prelude::ZeroCopySend,
{
    let node = RunNode::<S>::for_run(run, St::COMPONENT)?;
    let wake = node.wake(St::COMPONENT)?;
    let input = node.inbox::<St::Input>(St::INPUT)?;
    let report_topic = crate::topology::rejections_topic(St::COMPONENT);
    let reports = report_topic
        .map(|t| node.outbox::<RejectionReport>(t, &crate::topology::stream(t).consumer_components()).map(|o| (t, o)))
        .transpose()?;
    let consumers = crate::topology::stream(St::OUTPUT).consumer_components();
    let output = node.outbox::<St::Output>(St::OUTPUT, &consumers)?;
    crate::peer::announce(&node)?;
    let mut report = StageReport::default();
    let context = StageContext { run_tag: node.run_tag, patience: patience(run), sim: run.sim() };
    let result = drive(stage, &input, &output, &wake, context, &mut report);
    if let (Some((topic, reports)), Ok(())) = (&reports, &result) {
        send_rejections(reports, topic, node.run_tag, &report.rejected, monotonic_ns())?;
    }
    result.map(|()| report)
}
