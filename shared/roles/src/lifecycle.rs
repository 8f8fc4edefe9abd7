//! One lifecycle for every component of a run, whatever its role: its node, its ports as the
//! topology gives them (inputs before outputs), what it builds while its peers start, the
//! start-up handshake, then its loop. The three roles ([`crate::source`], [`crate::stage`],
//! [`crate::sink`]) differ only in what they build and how they loop ([`Role`]).
//!
//! The handshake: every component but the simulator rings the simulator once its ports are
//! up; the simulator waits until every peer's readiness stream has its publisher. Then each
//! moves its loop to the core the launcher named ([`crate::placement::settle`]).

use crate::peer::{PeerError, announce, await_peers};
use iceoryx2::prelude::Service;
use inhand_frames::component::{Component, Engine};
use inhand_transport::port_set::PortSet;
use inhand_transport::ports::Patience;
use inhand_transport::transport::RunNode;
use std::time::Duration;

/// What a component's role knows of its run: the run's definition (`inhand-runtime`'s `Run`)
/// gives it, so that the roles depend on no command line or configuration.
#[derive(Debug, Clone)]
pub struct RunContext {
    pub run_id: String,
    /// The engine, which names the simulator's process in errors.
    pub sim: Engine,
    /// Whether waits spin instead of blocking.
    pub spin: bool,
    pub patience: Patience,
    /// How the source paces the episode (lockstep, or the wall clock).
    pub pacing: Pacing,
}

/// Pacing: lockstep, or the wall clock with a period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pacing {
    Lockstep,
    /// `spin` busy-waits for the tick instead of sleeping.
    Realtime {
        period: Duration,
        spin: bool,
    },
}

/// A role of the run's components: what it builds once its ports are up, and its loop.
pub trait Role<S: Service>: Sized {
    /// The component this role is in the run.
    const COMPONENT: Component;
    /// What the loop drives, built while the peers start (the scene, the log file).
    type Built;
    /// What the episode leaves.
    type Output;
    type Error: From<PeerError>;

    /// Builds what the loop drives; `run_tag` is the tag of this run's frames.
    fn build(self, run_tag: u64) -> Result<Self::Built, Self::Error>;

    /// The loop, from the first frame to the episode's end.
    fn drive(
        built: Self::Built,
        node: &RunNode<S>,
        ports: &PortSet<S>,
        context: &RunContext,
    ) -> Result<Self::Output, Self::Error>;
}

/// Runs `role` as its component of the run `context` names, from its node to its loop's end.
pub fn run_role<S: Service, R: Role<S>>(context: &RunContext, role: R) -> Result<R::Output, R::Error> {
    let opened = || {
        let node = RunNode::<S>::in_run(&context.run_id, R::COMPONENT, context.sim, context.spin)?;
        let ports = PortSet::open(&node, R::COMPONENT)?;
        Ok::<_, inhand_transport::TransportError>((node, ports))
    };
    let (node, ports) = opened().map_err(PeerError::from)?;
    let built = role.build(node.run_tag)?;
    handshake(&node, &ports, context)?;
    R::drive(built, &node, &ports, context)
}

/// The start-up handshake of `ports.component`.
fn handshake<S: Service>(node: &RunNode<S>, ports: &PortSet<S>, context: &RunContext) -> Result<(), PeerError> {
    if ports.component == Component::Simulator {
        await_peers(node, &ports.wake, context.patience.startup, context.sim)?;
        crate::placement::settle();
        Ok(())
    } else {
        Ok(announce(node)?)
    }
}
