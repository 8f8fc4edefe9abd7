//! The runtime in memory: a stage driven by the very loop the processes run, its input a list
//! of frames, its output collected, its clock virtual. What a stage answers to a corrupt,
//! repeated or foreign frame, and what it does at the episode's end or when its input stops,
//! is unit-tested with it, without iceoryx2 or processes.

use super::{Patience, Publish, Receive, Stage, StageContext, StageError, StageReport, Waiter, drive};
use crate::transport::TransportError;
use inhand_frames::component::{Component, Engine};
use std::cell::{Cell, RefCell};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// Frames waiting to be taken.
pub struct MemoryInbox<T> {
    frames: RefCell<VecDeque<T>>,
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
}

/// What one in-memory run of a stage gave.
#[derive(Debug)]
pub struct MemoryRun<T> {
    pub result: Result<(), StageError>,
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
    let inbox = MemoryInbox { frames: RefCell::new(inputs.into_iter().collect()) };
    let outbox = MemoryOutbox { sent: RefCell::new(Vec::new()) };
    let waiter = VirtualWaiter {
        start: Instant::now(),
        elapsed: Cell::new(Duration::ZERO),
        stamps: Cell::new(0),
        dead: dead.to_vec(),
    };
    let patience = Patience { startup: Duration::from_secs(20), peer: Duration::from_secs(2) };
    let mut report = StageReport::default();
    let context = StageContext { run_tag, patience, sim: Engine::Rapier };
    let result = drive(stage, &inbox, &outbox, &waiter, context, &mut report);
    MemoryRun { result, report, sent: outbox.sent.into_inner(), waited: waiter.elapsed.get() }
}
