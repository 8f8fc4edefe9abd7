//! A component's ports, opened from the run's topology rather than by name: every stream the
//! topology gives the component, a subscriber for each it consumes and a publisher (with
//! notifiers for the stream's consumers) for each it produces. The roles take their ports
//! from here, so the topology is the one place that says who talks to whom.
//!
//! Order matters to the start-up handshake: the wake-up listener first, then the inputs, then
//! the outputs with the component's readiness stream last — its publisher's presence tells
//! the simulator that every port of the component is up.

use crate::ports::TransportError;
use crate::transport::{Inbox, Outbox, RunNode, Wake};
use core::fmt::Debug;
use iceoryx2::prelude::{Service, ZeroCopySend};
use inhand_frames::component::Component;
use inhand_frames::{FrameHeader, GroundTruth, JointCommand, RejectionReport, SimState};
use inhand_protocol::topology::awaited_by_the_simulator;
use inhand_protocol::topology::{FrameKind, STREAMS, Stream, readiness_stream};

/// A frame type a stream can carry: the kind the topology names it by, and the typed ports
/// in the type-erased sets below.
pub trait Carried: Debug + ZeroCopySend + Copy + 'static {
    const KIND: FrameKind;
    fn inbox<S: Service>(any: &AnyInbox<S>) -> Option<&Inbox<S, Self>>;
    fn outbox<S: Service>(any: &AnyOutbox<S>) -> Option<&Outbox<S, Self>>;
    fn into_inbox<S: Service>(any: AnyInbox<S>) -> Result<Inbox<S, Self>, AnyInbox<S>>;
    fn into_outbox<S: Service>(any: AnyOutbox<S>) -> Result<Outbox<S, Self>, AnyOutbox<S>>;
}

macro_rules! carried {
    ($($kind:ident),*) => {
        /// A subscriber of one of the frame types.
        pub enum AnyInbox<S: Service> { $($kind(Inbox<S, $kind>)),* }
        /// A publisher of one of the frame types.
        pub enum AnyOutbox<S: Service> { $($kind(Outbox<S, $kind>)),* }
        $(impl Carried for $kind {
            const KIND: FrameKind = FrameKind::$kind;
            fn inbox<S: Service>(any: &AnyInbox<S>) -> Option<&Inbox<S, Self>> {
                match any { AnyInbox::$kind(inbox) => Some(inbox), #[allow(unreachable_patterns)] _ => None }
            }
            fn outbox<S: Service>(any: &AnyOutbox<S>) -> Option<&Outbox<S, Self>> {
                match any { AnyOutbox::$kind(outbox) => Some(outbox), #[allow(unreachable_patterns)] _ => None }
            }
            fn into_inbox<S: Service>(any: AnyInbox<S>) -> Result<Inbox<S, Self>, AnyInbox<S>> {
                match any { AnyInbox::$kind(inbox) => Ok(inbox), #[allow(unreachable_patterns)] other => Err(other) }
            }
            fn into_outbox<S: Service>(any: AnyOutbox<S>) -> Result<Outbox<S, Self>, AnyOutbox<S>> {
                match any { AnyOutbox::$kind(outbox) => Ok(outbox), #[allow(unreachable_patterns)] other => Err(other) }
            }
        })*
        fn open_inbox<S: Service>(node: &RunNode<S>, stream: &Stream) -> Result<AnyInbox<S>, TransportError> {
            Ok(match stream.frame { $(FrameKind::$kind => AnyInbox::$kind(node.inbox(stream.topic)?)),* })
        }
        fn open_outbox<S: Service>(node: &RunNode<S>, stream: &Stream) -> Result<AnyOutbox<S>, TransportError> {
            let consumers = stream.consumer_components();
            Ok(match stream.frame { $(FrameKind::$kind => AnyOutbox::$kind(node.outbox(stream.topic, &consumers)?)),* })
        }
        /// How many publishers `stream` has now (opens the service, creates no port).
        pub fn publishers<S: Service>(node: &RunNode<S>, stream: &Stream) -> Result<usize, TransportError> {
            Ok(match stream.frame { $(FrameKind::$kind => node.connected::<$kind>(stream.topic)?.0),* })
        }
    };
}
carried!(SimState, GroundTruth, JointCommand, FrameHeader, RejectionReport);

/// Every port of one component in a run, as the topology gives them.
pub struct PortSet<S: Service> {
    pub component: Component,
    /// The component's wake-up listener.
    pub wake: Wake<S>,
    inboxes: Vec<(&'static str, AnyInbox<S>)>,
    outboxes: Vec<(&'static str, AnyOutbox<S>)>,
}

/// The streams `component` consumes, and those it produces in the order they are opened.
pub fn streams_of(component: Component) -> (Vec<&'static Stream>, Vec<&'static Stream>) {
    let inputs = STREAMS.iter().filter(|s| s.consumer_components().contains(&component)).collect();
    let ready = readiness_stream(component).map(|s| s.topic);
    let mut outputs: Vec<&Stream> = STREAMS.iter().filter(|s| s.producer == component).collect();
    outputs.sort_by_key(|s| Some(s.topic) == ready);
    (inputs, outputs)
}

impl<S: Service> PortSet<S> {
    /// Opens the wake-up listener, the inputs, then the outputs of `node`'s component.
    pub fn open(node: &RunNode<S>, component: Component) -> Result<Self, TransportError> {
        let wake = node.wake(component)?;
        let (inputs, outputs) = streams_of(component);
        let inboxes =
            inputs.iter().map(|s| Ok((s.topic, open_inbox(node, s)?))).collect::<Result<_, TransportError>>()?;
        let outboxes =
            outputs.iter().map(|s| Ok((s.topic, open_outbox(node, s)?))).collect::<Result<_, TransportError>>()?;
        Ok(Self { component, wake, inboxes, outboxes })
    }

    /// The subscriber of `topic`; an error if the topology gives this component no such input
    /// of frame `T` (a programming error, caught by the first test that runs the role).
    pub fn inbox<T: Carried>(&self, topic: &str) -> Result<&Inbox<S, T>, TransportError> {
        let found = self.inboxes.iter().find(|(t, _)| *t == topic).and_then(|(_, any)| T::inbox(any));
        found.ok_or_else(|| self.not_in_topology("input", topic, T::KIND))
    }

    /// The publisher of `topic`, likewise.
    pub fn outbox<T: Carried>(&self, topic: &str) -> Result<&Outbox<S, T>, TransportError> {
        let found = self.outboxes.iter().find(|(t, _)| *t == topic).and_then(|(_, any)| T::outbox(any));
        found.ok_or_else(|| self.not_in_topology("output", topic, T::KIND))
    }

    /// Moves the subscriber of `topic` out of the set (for a caller that holds its ports for
    /// the whole run and reads them every cycle); the same error as [`Self::inbox`].
    pub fn take_inbox<T: Carried>(&mut self, topic: &str) -> Result<Inbox<S, T>, TransportError> {
        let at = self.inboxes.iter().position(|(t, any)| *t == topic && T::inbox(any).is_some());
        let any = at.map(|k| self.inboxes.remove(k).1);
        any.and_then(|a| T::into_inbox(a).ok()).ok_or_else(|| self.not_in_topology("input", topic, T::KIND))
    }

    /// Moves the publisher of `topic` out of the set, likewise.
    pub fn take_outbox<T: Carried>(&mut self, topic: &str) -> Result<Outbox<S, T>, TransportError> {
        let at = self.outboxes.iter().position(|(t, any)| *t == topic && T::outbox(any).is_some());
        let any = at.map(|k| self.outboxes.remove(k).1);
        any.and_then(|a| T::into_outbox(a).ok()).ok_or_else(|| self.not_in_topology("output", topic, T::KIND))
    }

    fn not_in_topology(&self, what: &'static str, topic: &str, kind: FrameKind) -> TransportError {
        TransportError::NotInTopology { component: self.component, what, topic: topic.to_string(), frame: kind.name() }
    }
}

/// Components whose ports are not all up yet, of those the simulator waits for: a component
/// opens its readiness stream last (see above), so that publisher means it is ready.
pub fn missing_components<S: Service>(node: &RunNode<S>) -> Result<Vec<Component>, TransportError> {
    let mut missing = Vec::new();
    for (component, stream) in awaited_by_the_simulator() {
        if publishers(node, stream)? == 0 {
            missing.push(component);
        }
    }
    Ok(missing)
}

#[cfg(test)]
mod tests {
    use super::*;
    use Component::{Controller, Noise, Recorder, Simulator};
    use inhand_protocol::topology::topic;

    fn topics(streams: &[&Stream]) -> Vec<&'static str> {
        streams.iter().map(|s| s.topic).collect()
    }

    #[test]
    fn each_component_opens_what_the_topology_gives_it_with_its_readiness_stream_last() {
        let (inputs, outputs) = streams_of(Simulator);
        assert_eq!(topics(&inputs), [topic::COMMAND, topic::RECORDER_ACK]);
        assert_eq!(topics(&outputs), [topic::GROUND_TRUTH, topic::SIMULATOR_REJECTIONS, topic::SIM_STATE]);
        let (inputs, outputs) = streams_of(Controller);
        assert_eq!(topics(&inputs), [topic::SENSED_STATE]);
        assert_eq!(topics(&outputs), [topic::CONTROLLER_REJECTIONS, topic::COMMAND]);
        let (inputs, outputs) = streams_of(Noise);
        assert_eq!((topics(&inputs), topics(&outputs)), (vec![topic::SIM_STATE], vec![topic::SENSED_STATE]));
        let (inputs, outputs) = streams_of(Recorder);
        assert_eq!(inputs.len(), 6);
        assert_eq!(topics(&outputs), [topic::RECORDER_ACK]);
    }

    #[test]
    fn a_port_the_topology_does_not_give_is_an_error_naming_it() {
        let run = format!("portset{}", std::process::id());
        let node = RunNode::<iceoryx2::prelude::local::Service>::new(&run, Noise).unwrap();
        let ports = PortSet::open(&node, Noise).unwrap();
        assert!(ports.inbox::<SimState>(topic::SIM_STATE).is_ok());
        assert!(ports.outbox::<SimState>(topic::SENSED_STATE).is_ok());
        let wrong = ports.inbox::<JointCommand>(topic::COMMAND).err().unwrap().to_string();
        assert_eq!(wrong, "the topology gives the noise component no input command of JointCommand frames");
        let wrong_type = ports.inbox::<GroundTruth>(topic::SIM_STATE).err().unwrap().to_string();
        assert_eq!(wrong_type, "the topology gives the noise component no input sim_state of GroundTruth frames");
    }
}
