//! What every role does with its peers, written once: the start-up handshake (each component
//! opens its subscribers, then its publishers, then rings the simulator; the simulator waits
//! until every peer's first publisher exists), and the one error for a peer that never came
//! up, fell silent or died.

use iceoryx2::prelude::Service;
use inhand_frames::component::{Component, Engine, process_names};
use inhand_transport::port_set::missing_components;
use inhand_transport::ports::{TransportError, Waiter};
use inhand_transport::transport::{RunNode, Wake};
use std::time::Duration;

/// Why a role stopped because of a peer (or its transport).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PeerError {
    #[error(transparent)]
    Transport(TransportError),
    #[error("{} not up after {seconds} s", process_names(.missing, *.sim))]
    NotUp { missing: Vec<Component>, sim: Engine, seconds: f64 },
    /// Alive, but nothing came within the timeout.
    #[error("no {what} for cycle {seq} within {seconds} s: {who} stopped answering")]
    Silent { what: String, seq: u64, seconds: f64, who: String },
    /// The role's own source failed (a Python engine raised): not a peer's doing.
    #[error("{0}")]
    Source(String),
    /// Its node is dead (killed, or crashed) while this role waited for it.
    #[error("{} died (its iceoryx2 node is dead) with {what} of cycle {seq} still to come", process_names(.dead, *.sim))]
    Died { dead: Vec<Component>, sim: Engine, what: String, seq: u64 },
}

impl inhand_protocol::Classify for PeerError {
    fn exit_kind(&self) -> inhand_protocol::ExitKind {
        use inhand_protocol::ExitKind;
        match self {
            PeerError::Transport(e) => e.exit_kind(),
            PeerError::NotUp { .. } => ExitKind::PeersNotUp,
            PeerError::Silent { .. } => ExitKind::PeerSilent,
            PeerError::Died { .. } => ExitKind::PeerDied,
            PeerError::Source(_) => ExitKind::Internal,
        }
    }
}

impl From<TransportError> for PeerError {
    fn from(e: TransportError) -> Self {
        PeerError::Transport(e)
    }
}

/// What a role was waiting for when it stopped: turns a dead peer into [`PeerError::Died`]
/// naming it, any other transport error into [`PeerError::Transport`].
pub fn waiting_for(what: impl Into<String>, seq: u64) -> impl FnOnce(TransportError) -> PeerError {
    move |e| match e {
        TransportError::PeerDied { dead, sim } => PeerError::Died { dead, sim, what: what.into(), seq },
        other => PeerError::Transport(other),
    }
}

/// The silence of `who` (processes) while waiting `seconds` for `what` of cycle `seq`.
pub fn silent(what: impl Into<String>, seq: u64, timeout: Duration, who: impl Into<String>) -> PeerError {
    PeerError::Silent { what: what.into(), seq, seconds: timeout.as_secs_f64(), who: who.into() }
}

/// The handshake's hello: this component's ports are up (its publishers exist), so the
/// simulator may start; then its loop moves to the core the launcher named.
pub fn announce<S: Service>(node: &RunNode<S>) -> Result<(), TransportError> {
    node.doorbell(Component::Simulator)?.ring()?;
    crate::placement::settle();
    Ok(())
}

/// The simulator's side of the handshake: waits until every peer the topology names is up.
/// Every peer rings once its ports exist; the timed wait only covers a ring sent before this
/// listener existed.
pub fn await_peers<S: Service>(
    node: &RunNode<S>,
    wake: &Wake<S>,
    timeout: Duration,
    sim: Engine,
) -> Result<(), PeerError> {
    let started = wake.now();
    loop {
        let missing = missing_components(node)?;
        if missing.is_empty() {
            return Ok(());
        }
        if wake.now().duration_since(started) > timeout {
            return Err(PeerError::NotUp { missing, sim, seconds: timeout.as_secs_f64() });
        }
        Waiter::wait(wake, Duration::from_millis(100))?;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dead_peer_is_named_with_what_was_awaited() {
        let died = TransportError::PeerDied { dead: vec![Component::Controller], sim: Engine::Rapier };
        let e = waiting_for("command", 7)(died);
        assert_eq!(
            e.to_string(),
            "inhand-controller died (its iceoryx2 node is dead) with command of cycle 7 still to come"
        );
        let silent = silent("command", 7, Duration::from_secs(2), "inhand-controller");
        assert_eq!(silent.to_string(), "no command for cycle 7 within 2 s: inhand-controller stopped answering");
    }
}
