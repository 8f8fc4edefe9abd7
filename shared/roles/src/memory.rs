//! The runtime in memory: each role (source, stage, sink) driven by the very loop the
//! processes run, its inputs lists of frames, its outputs collected, its clock virtual. What
//! a component answers to a corrupt, repeated or foreign frame, and what it does at the
//! episode's end or when a peer falls silent or dies, is unit-tested with it, without
//! iceoryx2 or processes.

use crate::peer::PeerError;
use crate::sink::{self, Sink, SinkContext, SinkError, SinkPorts, SinkReport};
use crate::source::{self, Pacing, Source, SourceContext, SourcePorts, SourceReport};
use crate::stage::{Stage, StageContext, StageReport, drive};
use inhand_frames::component::{Component, Engine};
use inhand_frames::{FrameHeader, GroundTruth, JOINTS, JointCommand, RejectionReport, SimState};
use inhand_transport::ports::{Patience, Publish, Receive, Ring, Waiter};
use inhand_transport::transport::TransportError;
use std::cell::{Cell, RefCell};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// Frames waiting to be taken.
pub struct MemoryInbox<T> {
    frames: RefCell<VecDeque<T>>,
}

impl<T> MemoryInbox<T> {
    pub fn new(frames: impl IntoIterator<Item = T>) -> Self {
        Self { frames: RefCell::new(frames.into_iter().collect()) }
    }

    pub fn push(&self, frame: T) {
        self.frames.borrow_mut().push_back(frame);
    }
}

impl<T> Receive<T> for MemoryInbox<T> {
    fn take(&self) -> Result<Option<T>, TransportError> {
        Ok(self.frames.borrow_mut().pop_front())
    }
}

/// Frames sent, with the consumers each one woke.
pub struct MemoryOutbox<T> {
    sent: RefCell<Vec<(T, Vec<Component>)>>,
}

impl<T> Default for MemoryOutbox<T> {
    fn default() -> Self {
        Self { sent: RefCell::new(Vec::new()) }
    }
}

impl<T> MemoryOutbox<T> {
    pub fn into_sent(self) -> Vec<(T, Vec<Component>)> {
        self.sent.into_inner()
    }
}

/// Counts its rings.
#[derive(Default)]
pub struct MemoryDoorbell {
    rings: Cell<u64>,
}

impl Ring for MemoryDoorbell {
    fn ring(&self) -> Result<(), TransportError> {
        self.rings.set(self.rings.get() + 1);
        Ok(())
    }
}

impl<T> Publish<T> for MemoryOutbox<T> {
    fn publish(&self, frame: T, wake: &[Component]) -> Result<(), TransportError> {
        self.sent.borrow_mut().push((frame, wake.to_vec()));
        Ok(())
    }
}

/// A virtual clock: waiting advances it by the whole timeout at once (nothing else will come),
/// so a silent input times out at once; stamps count up by 1 µs.
pub struct VirtualWaiter {
    start: Instant,
    elapsed: Cell<Duration>,
    stamps: Cell<u64>,
    dead: Vec<Component>,
}

impl VirtualWaiter {
    /// A clock at zero whose dead-peer check finds `dead`.
    pub fn new(dead: &[Component]) -> Self {
        Self { start: Instant::now(), elapsed: Cell::new(Duration::ZERO), stamps: Cell::new(0), dead: dead.to_vec() }
    }

    /// The virtual time that has passed.
    pub fn elapsed(&self) -> Duration {
        self.elapsed.get()
    }
}

impl Waiter for VirtualWaiter {
    fn now(&self) -> Instant {
        self.start + self.elapsed.get()
    }

    fn wait(&self, timeout: Duration) -> Result<(), TransportError> {
        self.elapsed.set(self.elapsed.get() + timeout);
        Ok(())
    }

    fn check_peers(&self) -> Result<(), TransportError> {
        if self.dead.is_empty() {
            Ok(())
        } else {
            Err(TransportError::PeerDied { dead: self.dead.clone(), sim: Engine::Rapier })
        }
    }

    fn stamp_ns(&self) -> u64 {
        self.stamps.set(self.stamps.get() + 1000);
        self.stamps.get()
    }

    fn drain(&self) -> Result<(), TransportError> {
        Ok(())
    }

    fn sleep_until(&self, deadline: Instant, _spin: bool) {
        let at = deadline.saturating_duration_since(self.start);
        if at > self.elapsed.get() {
            self.elapsed.set(at);
        }
    }
}

/// The timeouts of every in-memory run: 20 s to start, 2 s between frames.
pub const PATIENCE: Patience = Patience { startup: Duration::from_secs(20), peer: Duration::from_secs(2) };

/// What one in-memory run of a stage gave.
#[derive(Debug)]
pub struct MemoryRun<T> {
    pub result: Result<(), PeerError>,
    pub report: StageReport,
    /// Every frame sent, in order, with the consumers it woke.
    pub sent: Vec<(T, Vec<Component>)>,
    /// The virtual time the run took (a silent input shows as its timeout).
    pub waited: Duration,
}

impl<T> MemoryRun<T> {
    pub fn frames(&self) -> Vec<&T> {
        self.sent.iter().map(|(f, _)| f).collect()
    }
}

/// Runs `stage` over `inputs` of the run tagged `run_tag`; `dead` are peers the dead-peer
/// check finds dead.
pub fn run_in_memory<St: Stage>(
    stage: &mut St,
    inputs: impl IntoIterator<Item = St::Input>,
    run_tag: u64,
    dead: &[Component],
) -> MemoryRun<St::Output> {
    let inbox = MemoryInbox::new(inputs);
    let outbox = MemoryOutbox::default();
    let waiter = VirtualWaiter::new(dead);
    let mut report = StageReport::default();
    let context = StageContext { run_tag, patience: PATIENCE, sim: Engine::Rapier };
    let result = drive(stage, &inbox, &outbox, &waiter, context, &mut report);
    MemoryRun { result, report, sent: outbox.sent.into_inner(), waited: waiter.elapsed.get() }
}

/// A state publisher whose peers answer at once: each state published is handed to `answer`,
/// and what it returns is what the source then finds waiting.
struct Answering<'a> {
    sent: RefCell<Vec<SimState>>,
    answer: RefCell<&'a mut dyn FnMut(&SimState) -> Answer>,
    commands: &'a MemoryInbox<JointCommand>,
    acks: &'a MemoryInbox<FrameHeader>,
}

/// What the source's peers send in answer to one state.
#[derive(Debug, Clone, Default)]
pub struct Answer {
    /// Commands, in the order they arrive (none: the controller is silent).
    pub commands: Vec<JointCommand>,
    /// Whether the recorder acknowledges the state at once.
    pub ack: bool,
}

impl Publish<SimState> for Answering<'_> {
    fn publish(&self, state: SimState, _wake: &[Component]) -> Result<(), TransportError> {
        self.sent.borrow_mut().push(state);
        let answer = (self.answer.borrow_mut())(&state);
        for c in answer.commands {
            self.commands.push(c);
        }
        if answer.ack {
            self.acks.push(state.header);
        }
        Ok(())
    }
}

/// What one in-memory run of a source gave.
#[derive(Debug)]
pub struct MemorySourceRun {
    pub result: Result<(), PeerError>,
    pub report: SourceReport,
    pub states: Vec<SimState>,
    pub truths: Vec<(GroundTruth, Vec<Component>)>,
    pub rejections: Vec<(RejectionReport, Vec<Component>)>,
    /// How often the recorder's doorbell rang.
    pub recorder_rings: u64,
    pub waited: Duration,
}

/// Runs `source` of the run tagged `run_tag`, paced by `pacing`, each state answered by
/// `answer` (standing for the noise injector, the controller and the recorder); `dead` are
/// peers the dead-peer check finds dead.
pub fn run_source_in_memory(
    source: &mut dyn Source,
    limits: [(f64, f64); JOINTS],
    pacing: Pacing,
    run_tag: u64,
    answer: &mut dyn FnMut(&SimState) -> Answer,
    dead: &[Component],
) -> MemorySourceRun {
    let commands = MemoryInbox::new([]);
    let acks = MemoryInbox::new([]);
    let states =
        Answering { sent: RefCell::new(Vec::new()), answer: RefCell::new(answer), commands: &commands, acks: &acks };
    let truths = MemoryOutbox::default();
    let rejections = MemoryOutbox::default();
    let recorder = MemoryDoorbell::default();
    let waiter = VirtualWaiter::new(dead);
    let ports = SourcePorts {
        commands: &commands,
        acks: &acks,
        states: &states,
        truths: &truths,
        rejections: &rejections,
        recorder: &recorder,
        waiter: &waiter,
    };
    let context = SourceContext { run_tag, peer_timeout: PATIENCE.peer, sim: Engine::Rapier, pacing };
    let mut report = SourceReport::default();
    let result = source::drive(source, &ports, context, limits, &mut report);
    MemorySourceRun {
        result,
        report,
        states: states.sent.into_inner(),
        truths: truths.into_sent(),
        rejections: rejections.into_sent(),
        recorder_rings: recorder.rings.get(),
        waited: waiter.elapsed(),
    }
}

/// The frames a sink finds waiting, per stream, in the order they arrive.
#[derive(Debug, Clone, Default)]
pub struct SinkInputs {
    pub truths: Vec<GroundTruth>,
    pub states: Vec<SimState>,
    pub sensed: Vec<SimState>,
    pub commands: Vec<JointCommand>,
    pub controller_rejections: Vec<RejectionReport>,
    pub simulator_rejections: Vec<RejectionReport>,
}

/// What one in-memory run of a sink gave.
#[derive(Debug)]
pub struct MemorySinkRun<E> {
    pub result: Result<(), SinkError<E>>,
    pub report: SinkReport,
    /// The acknowledgements sent, in order.
    pub acks: Vec<FrameHeader>,
    pub waited: Duration,
}

/// Runs `sink` of the run tagged `run_tag` over `inputs` (all there from the start; nothing
/// else comes), in lockstep or `realtime`; `dead` are peers the dead-peer check finds dead.
pub fn run_sink_in_memory<K: Sink>(
    sink: &mut K,
    inputs: SinkInputs,
    run_tag: u64,
    realtime: bool,
    dead: &[Component],
) -> MemorySinkRun<K::Error> {
    let truths = MemoryInbox::new(inputs.truths);
    let states = MemoryInbox::new(inputs.states);
    let sensed = MemoryInbox::new(inputs.sensed);
    let commands = MemoryInbox::new(inputs.commands);
    let controller = MemoryInbox::new(inputs.controller_rejections);
    let simulator = MemoryInbox::new(inputs.simulator_rejections);
    let acks = MemoryOutbox::default();
    let waiter = VirtualWaiter::new(dead);
    let ports = SinkPorts {
        truths: &truths,
        states: &states,
        sensed: &sensed,
        commands: &commands,
        controller_rejections: &controller,
        simulator_rejections: &simulator,
        acks: &acks,
        waiter: &waiter,
    };
    let context = SinkContext { run_tag, patience: PATIENCE, sim: Engine::Rapier, realtime };
    let mut report = SinkReport::default();
    let result = sink::drive(sink, &ports, context, &mut report);
    MemorySinkRun {
        result,
        report,
        acks: acks.into_sent().into_iter().map(|(a, _)| a).collect(),
        waited: waiter.elapsed(),
    }
}
