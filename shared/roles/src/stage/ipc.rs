//! A stage's role on iceoryx2: nothing to build; its loop answers each input, and its
//! rejection counts go to the recorder at the end. Generic over the service type:
//! inhand's futex service or `ipc::Service` between processes, `local::Service` between the
//! threads of one process.

use super::{Stage, StageContext, StageReport, drive};
use crate::lifecycle::{Role, RunContext, run_role};
use crate::peer::PeerError;
use iceoryx2::prelude::Service;
use inhand_frames::RejectionReport;
use inhand_frames::component::Component;
use inhand_transport::port_set::{Carried, PortSet};
use inhand_transport::ports::send_rejections;
use inhand_transport::transport::{RunNode, monotonic_ns};

/// A stage as its component's role.
pub struct StageRole<'a, St>(pub &'a mut St);

impl<'a, S: Service, St: Stage> Role<S> for StageRole<'a, St>
where
    St::Input: Carried,
    St::Output: Carried,
{
    const COMPONENT: Component = St::COMPONENT;
    type Built = &'a mut St;
    type Output = StageReport;
    type Error = PeerError;

    fn build(self, _run_tag: u64) -> Result<Self::Built, PeerError> {
        Ok(self.0)
    }

    fn drive(
        stage: &'a mut St,
        node: &RunNode<S>,
        ports: &PortSet<S>,
        context: &RunContext,
    ) -> Result<StageReport, PeerError> {
        let input = ports.inbox::<St::Input>(St::INPUT)?;
        let output = ports.outbox::<St::Output>(St::OUTPUT)?;
        let reports = inhand_protocol::topology::rejections_topic(St::COMPONENT)
            .map(|t| ports.outbox::<RejectionReport>(t).map(|o| (t, o)))
            .transpose()?;
        let mut report = StageReport::default();
        let stage_context = StageContext { run_tag: node.run_tag, patience: context.patience, sim: context.sim };
        let result = drive(stage, input, output, &ports.wake, stage_context, &mut report);
        if let (Some((topic, reports)), Ok(())) = (&reports, &result) {
            send_rejections(*reports, topic, node.run_tag, &report.rejected, monotonic_ns())?;
        }
        result.map(|()| report)
    }
}

/// Runs `stage` as its component of the run `context` names until the episode's last input.
pub fn run_stage<S: Service, St: Stage>(context: &RunContext, stage: &mut St) -> Result<StageReport, PeerError>
where
    St::Input: Carried,
    St::Output: Carried,
{
    run_role::<S, _>(context, StageRole(stage))
}
