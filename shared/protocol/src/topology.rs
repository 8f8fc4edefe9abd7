//! The run's graph as one value: every stream, its frame type, its producer, its consumers
//! and when each consumer is woken. The readiness check, the wake lists the components send
//! with, the rejection streams, the contract's `streams` (and so the Python side's
//! constants) are all read from [`STREAMS`]; nothing else names who talks to whom.
//!
//! Lockstep's hops: the simulator's state wakes the noise injector, the sensed state wakes the
//! controller, the command wakes the simulator. The recorder is off that path: it reads the
//! four streams of a cycle when the simulator rings it once every
//! `RECORDER_BATCH` cycles (`naming.rs`)
//! (after the batch's last command) and at the last state, and answers each batch with an
//! acknowledgement. In real time the simulator rings the recorder every cycle instead.

use inhand_frames::component::Component;
use serde::Serialize;

/// The frame streams' names, below the run's service-name root; [`STREAMS`] says who
/// produces and consumes each.
pub mod topic {
    /// The simulator's sensed state, noise-free.
    pub const SIM_STATE: &str = "sim_state";
    /// Ground truth for the recorder.
    pub const GROUND_TRUTH: &str = "ground_truth";
    /// The sensed state after the noise injector: what the controller reads.
    pub const SENSED_STATE: &str = "sensed_state";
    /// The controller's commands.
    pub const COMMAND: &str = "command";
    /// The recorder's acknowledgement of each recorded cycle (a bare header).
    pub const RECORDER_ACK: &str = "recorder_ack";
    /// The simulator's count of the commands it rejected, once, before the last state.
    pub const SIMULATOR_REJECTIONS: &str = "rejections/simulator";
    /// The controller's count of the sensed states it rejected, once, after the last state.
    pub const CONTROLLER_REJECTIONS: &str = "rejections/controller";
}

/// What a stream carries, for the type-erased readiness check and the contract.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum FrameKind {
    SimState,
    GroundTruth,
    JointCommand,
    FrameHeader,
    RejectionReport,
}

impl FrameKind {
    /// The frame's type name, as the layout lists it.
    pub fn name(self) -> &'static str {
        match self {
            FrameKind::SimState => "SimState",
            FrameKind::GroundTruth => "GroundTruth",
            FrameKind::JointCommand => "JointCommand",
            FrameKind::FrameHeader => "FrameHeader",
            FrameKind::RejectionReport => "RejectionReport",
        }
    }
}

/// When a consumer is woken by a stream's frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Wakes {
    /// After every frame.
    Every,
    /// Only by the episode's last frame (phase done); the others it reads when the
    /// simulator's batch doorbell rings.
    Last,
    /// Never by this stream: it reads the frames when something else wakes it.
    Never,
}

/// What a stream is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// One frame per cycle, on or beside the control path.
    Cycle,
    /// The recorder's acknowledgement of the last cycle it wrote, once a batch.
    Ack,
    /// A component's rejection counts, once, at the episode's end.
    Rejections,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Consumer {
    pub component: Component,
    pub woken: Wakes,
}

/// One frame stream of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stream {
    /// Below the run's service-name root (`inhand/<run id>/<topic>`).
    pub topic: &'static str,
    pub frame: FrameKind,
    pub role: Role,
    pub producer: Component,
    pub consumers: &'static [Consumer],
}

const fn consumer(component: Component, woken: Wakes) -> Consumer {
    Consumer { component, woken }
}

use Component::{Controller, Noise, Recorder, Simulator};

/// Every stream of a run.
pub const STREAMS: [Stream; 7] = [
    Stream {
        topic: topic::SIM_STATE,
        frame: FrameKind::SimState,
        role: Role::Cycle,
        producer: Simulator,
        consumers: &[consumer(Noise, Wakes::Every), consumer(Recorder, Wakes::Never)],
    },
    Stream {
        topic: topic::GROUND_TRUTH,
        frame: FrameKind::GroundTruth,
        role: Role::Cycle,
        producer: Simulator,
        consumers: &[consumer(Recorder, Wakes::Last)],
    },
    Stream {
        topic: topic::SENSED_STATE,
        frame: FrameKind::SimState,
        role: Role::Cycle,
        producer: Noise,
        consumers: &[consumer(Controller, Wakes::Every), consumer(Recorder, Wakes::Last)],
    },
    Stream {
        topic: topic::COMMAND,
        frame: FrameKind::JointCommand,
        role: Role::Cycle,
        producer: Controller,
        consumers: &[consumer(Simulator, Wakes::Every), consumer(Recorder, Wakes::Never)],
    },
    Stream {
        topic: topic::RECORDER_ACK,
        frame: FrameKind::FrameHeader,
        role: Role::Ack,
        producer: Recorder,
        consumers: &[consumer(Simulator, Wakes::Every)],
    },
    Stream {
        topic: topic::SIMULATOR_REJECTIONS,
        frame: FrameKind::RejectionReport,
        role: Role::Rejections,
        producer: Simulator,
        consumers: &[consumer(Recorder, Wakes::Every)],
    },
    Stream {
        topic: topic::CONTROLLER_REJECTIONS,
        frame: FrameKind::RejectionReport,
        role: Role::Rejections,
        producer: Controller,
        consumers: &[consumer(Recorder, Wakes::Every)],
    },
];

/// The stream of `topic`. Panics on a topic not in [`STREAMS`]: topics are constants, so
/// that is a programming error caught by the first test that opens it.
pub fn stream(topic: &str) -> &'static Stream {
    STREAMS.iter().find(|s| s.topic == topic).unwrap_or_else(|| panic!("no stream {topic} in the topology"))
}

impl Stream {
    /// Every consumer, for the outbox's notifiers.
    pub fn consumer_components(&self) -> Vec<Component> {
        self.consumers.iter().map(|c| c.component).collect()
    }

    /// The consumers a frame wakes: all that want every frame, and with the episode's last
    /// frame those that want the last.
    pub fn woken_by(&self, last: bool) -> Vec<Component> {
        let wanted = |w: Wakes| w == Wakes::Every || (last && w == Wakes::Last);
        self.consumers.iter().filter(|c| wanted(c.woken)).map(|c| c.component).collect()
    }
}

/// Every topic.
pub fn topics() -> Vec<&'static str> {
    STREAMS.iter().map(|s| s.topic).collect()
}

/// The stream a component reports its rejection counts on, if it reports any.
pub fn rejections_topic(component: Component) -> Option<&'static str> {
    STREAMS.iter().find(|s| s.producer == component && s.role == Role::Rejections).map(|s| s.topic)
}

/// The stream whose publisher tells that `component` is up: its first stream of frames, which
/// it opens after every other port.
pub fn readiness_stream(component: Component) -> Option<&'static Stream> {
    STREAMS.iter().find(|s| s.producer == component && s.role != Role::Rejections)
}

/// The components the simulator waits for before its first state: every producer but itself.
pub fn awaited_by_the_simulator() -> Vec<(Component, &'static Stream)> {
    Component::ALL.into_iter().filter(|c| *c != Simulator).filter_map(|c| readiness_stream(c).map(|s| (c, s))).collect()
}

/// The topology as the contract prints it.
#[derive(Debug, Serialize)]
pub struct StreamContract {
    pub topic: &'static str,
    pub frame: &'static str,
    pub role: Role,
    pub producer: &'static str,
    /// Consumer name → when it is woken.
    pub consumers: Vec<ConsumerContract>,
}

#[derive(Debug, Serialize)]
pub struct ConsumerContract {
    pub component: &'static str,
    pub woken: Wakes,
}

/// The doorbells that wake a component without a frame.
#[derive(Debug, Serialize)]
pub struct DoorbellContract {
    pub from: &'static str,
    pub to: &'static str,
    pub when: &'static str,
}

pub fn streams_contract() -> Vec<StreamContract> {
    STREAMS
        .iter()
        .map(|s| StreamContract {
            topic: s.topic,
            frame: s.frame.name(),
            role: s.role,
            producer: s.producer.name(),
            consumers: s
                .consumers
                .iter()
                .map(|c| ConsumerContract { component: c.component.name(), woken: c.woken })
                .collect(),
        })
        .collect()
}

/// Who rings whom without a frame, and when.
pub fn doorbells_contract() -> Vec<DoorbellContract> {
    let hello = "once, when its ports are up (the start-up handshake)";
    let mut bells: Vec<DoorbellContract> = [Noise, Controller, Recorder]
        .into_iter()
        .map(|c| DoorbellContract { from: c.name(), to: Simulator.name(), when: hello })
        .collect();
    bells.push(DoorbellContract {
        from: Simulator.name(),
        to: Recorder.name(),
        when: "lockstep: after every recorder_batch-th cycle's command; real time: every cycle",
    });
    bells
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_constant_is_a_stream_and_every_stream_has_one_producer() {
        for t in [
            topic::SIM_STATE,
            topic::GROUND_TRUTH,
            topic::SENSED_STATE,
            topic::COMMAND,
            topic::RECORDER_ACK,
            topic::SIMULATOR_REJECTIONS,
            topic::CONTROLLER_REJECTIONS,
        ] {
            assert_eq!(stream(t).topic, t);
        }
        let mut seen = topics();
        seen.sort();
        seen.dedup();
        assert_eq!(seen.len(), STREAMS.len(), "topics are unique");
    }

    #[test]
    fn the_control_path_is_a_ring_and_the_recorder_hears_every_cycle_stream() {
        // Each hop of lockstep wakes exactly the next stage.
        assert_eq!(stream(topic::SIM_STATE).woken_by(false), [Noise]);
        assert_eq!(stream(topic::SENSED_STATE).woken_by(false), [Controller]);
        assert_eq!(stream(topic::COMMAND).woken_by(false), [Simulator]);
        // The recorder reads every cycle stream, woken only by the last ground truth.
        for s in STREAMS.iter().filter(|s| s.role == Role::Cycle) {
            assert!(s.consumer_components().contains(&Recorder), "{}", s.topic);
        }
        assert_eq!(stream(topic::GROUND_TRUTH).woken_by(true), [Recorder]);
        assert!(stream(topic::GROUND_TRUTH).woken_by(false).is_empty());
    }

    #[test]
    fn readiness_and_rejections_are_read_from_the_table() {
        let awaited: Vec<_> = awaited_by_the_simulator().into_iter().map(|(c, s)| (c, s.topic)).collect();
        assert_eq!(
            awaited,
            [(Noise, topic::SENSED_STATE), (Controller, topic::COMMAND), (Recorder, topic::RECORDER_ACK)]
        );
        assert_eq!(rejections_topic(Simulator), Some(topic::SIMULATOR_REJECTIONS));
        assert_eq!(rejections_topic(Controller), Some(topic::CONTROLLER_REJECTIONS));
        assert_eq!(rejections_topic(Noise), None);
        let recorder_inputs = STREAMS.iter().filter(|s| s.consumer_components().contains(&Recorder)).count();
        assert_eq!(recorder_inputs, 6);
    }
}
