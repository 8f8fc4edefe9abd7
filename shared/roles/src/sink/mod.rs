//! The sink role: the component that joins the run's streams by cycle. It takes every frame
//! of its run into its cycle, hands the sink each complete cycle in order (the last one has
//! no command), acknowledges what it wrote (one acknowledgement a wake-up: the lockstep
//! source never runs more than a lag ahead of it), and collects the components' rejection
//! counts after the last cycle. Frames of another run, or of a cycle already written or
//! filled, are counted, never recorded. The recorder is a [`Sink`] feeding the log and the
//! metrics; [`ipc`] gives the loop iceoryx2 ports, `crate::memory` in-memory ones.

pub mod ipc;

use crate::peer::{PeerError, silent, waiting_for};
use inhand_frames::component::{Component, Engine};
use inhand_frames::validate::{RejectCounts, Rejection};
use inhand_frames::{FrameHeader, GroundTruth, JointCommand, Phase, RejectionReport, SimState};
use inhand_protocol::topology;
use inhand_transport::ports::{Frame, Patience, Publish, Receive, TransportError, Waiter, wait_until};
use inhand_transport::transport::topic;
use std::collections::BTreeMap;

/// One cycle: the true state, what the controller sensed, and its answer (none for the last).
/// The episode log is a sequence of these.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LogRecord {
    pub truth: GroundTruth,
    pub state: SimState,
    pub sensed: SimState,
    pub command: Option<JointCommand>,
}

/// What a sink does with the joined cycles.
pub trait Sink {
    type Error;
    /// One complete cycle, in sequence (the episode's last has no command).
    fn record(&mut self, record: &LogRecord) -> Result<(), Self::Error>;
    /// After the cycles of one wake-up, before they are acknowledged.
    fn flush(&mut self) -> Result<(), Self::Error>;
}

/// The ports of a sink, whatever carries the frames.
pub struct SinkPorts<'a> {
    pub truths: &'a dyn Receive<GroundTruth>,
    pub states: &'a dyn Receive<SimState>,
    pub sensed: &'a dyn Receive<SimState>,
    pub commands: &'a dyn Receive<JointCommand>,
    pub controller_rejections: &'a dyn Receive<RejectionReport>,
    pub simulator_rejections: &'a dyn Receive<RejectionReport>,
    pub acks: &'a dyn Publish<FrameHeader>,
    pub waiter: &'a dyn Waiter,
}

/// What a sink needs to know of its run.
#[derive(Debug, Clone, Copy)]
pub struct SinkContext {
    pub run_tag: u64,
    pub patience: Patience,
    pub sim: Engine,
    /// In real time a command may never come for a state: the cycle is written without it.
    pub realtime: bool,
}

/// What a sink did in one episode.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SinkReport {
    /// Cycles handed to the sink.
    pub written: u64,
    /// Real time: cycles whose frames never all came (a starved sink's buffers overflowed).
    pub lost_cycles: u64,
    /// Frames not recorded: another run's (`other_run`), or a cycle's second copy or one
    /// already written (`repeats`).
    pub rejected: RejectCounts,
    /// The controller's and the simulator's counts of what they rejected, as reported.
    pub controller_inputs: Option<RejectCounts>,
    pub simulator_commands: Option<RejectCounts>,
}

/// Why a sink stopped before the episode's end.
#[derive(Debug, thiserror::Error)]
pub enum SinkError<E> {
    /// A peer fell silent or died: what was recorded stands, the episode failed.
    #[error(transparent)]
    Peer(#[from] PeerError),
    /// The sink itself failed (it could not write).
    #[error(transparent)]
    Sink(E),
}

impl<E> From<TransportError> for SinkError<E> {
    fn from(e: TransportError) -> Self {
        SinkError::Peer(PeerError::Transport(e))
    }
}

/// The frames of one cycle as they arrive.
#[derive(Default)]
struct Cycle {
    truth: Option<GroundTruth>,
    state: Option<SimState>,
    sensed: Option<SimState>,
    command: Option<JointCommand>,
}

impl Cycle {
    fn is_last(&self) -> bool {
        self.state.is_some_and(|s| s.header.phase() == Some(Phase::Done))
    }

    /// Everything but the command is in.
    fn observed(&self) -> bool {
        self.truth.is_some() && self.state.is_some() && self.sensed.is_some()
    }

    fn complete(&self) -> bool {
        self.observed() && (self.command.is_some() || self.is_last())
    }

    /// What is still to come, as (what, from whom).
    fn missing(&self) -> Vec<(&'static str, Component)> {
        let producer = |t| topology::stream(t).producer;
        [
            (self.truth.is_none(), topic::GROUND_TRUTH),
            (self.state.is_none(), topic::SIM_STATE),
            (self.sensed.is_none(), topic::SENSED_STATE),
            (self.command.is_none() && !self.is_last(), topic::COMMAND),
        ]
        .into_iter()
        .filter(|(m, _)| *m)
        .map(|(_, t)| (t, producer(t)))
        .collect()
    }
}

/// Takes every waiting frame of one stream into its cycle: those of this run, from cycle
/// `next` on, the first of each cycle; the others are counted.
fn sort_in<T: Frame>(
    inbox: &dyn Receive<T>,
    tag: u64,
    next: u64,
    cycles: &mut BTreeMap<u64, Cycle>,
    rejected: &mut RejectCounts,
    slot: impl Fn(&mut Cycle) -> &mut Option<T>,
) -> Result<(), TransportError> {
    while let Some(frame) = inbox.take()? {
        let header = frame.header();
        if header.run_tag != tag {
            rejected.add(Rejection::OtherRun);
            continue;
        }
        if header.seq < next {
            rejected.add(Rejection::Repeat);
            continue;
        }
        let slot = slot(cycles.entry(header.seq).or_default());
        if slot.is_some() {
            rejected.add(Rejection::Repeat);
        } else {
            *slot = Some(frame);
        }
    }
    Ok(())
}

/// Takes the rejection reports of this run that have come.
fn take_reports(ports: &SinkPorts, run_tag: u64, report: &mut SinkReport) -> Result<(), TransportError> {
    for (inbox, counts) in [
        (ports.controller_rejections, &mut report.controller_inputs),
        (ports.simulator_rejections, &mut report.simulator_commands),
    ] {
        while let Some(r) = inbox.take()? {
            if r.header.run_tag == run_tag {
                *counts = Some(RejectCounts::from_report(&r));
            } else {
                report.rejected.add(Rejection::OtherRun);
            }
        }
    }
    Ok(())
}

/// The components whose rejection report has not come.
fn reports_missing(report: &SinkReport) -> Vec<Component> {
    let reporters = [topic::CONTROLLER_REJECTIONS, topic::SIMULATOR_REJECTIONS].map(|t| topology::stream(t).producer);
    [report.controller_inputs.is_none(), report.simulator_commands.is_none()]
        .into_iter()
        .zip(reporters)
        .filter(|(missing, _)| *missing)
        .map(|(_, c)| c)
        .collect()
}

/// Runs `sink` over its ports until the episode's last cycle and the rejection reports are
/// in, or the error that stopped it. The report is filled in either case: a run that failed
/// takes what reports have come.
pub fn drive<K: Sink>(
    sink: &mut K,
    ports: &SinkPorts,
    context: SinkContext,
    report: &mut SinkReport,
) -> Result<(), SinkError<K::Error>> {
    match join(sink, ports, context, report) {
        Ok(()) => Ok(wait_for_reports(ports, context, report)?),
        Err(e) => {
            let _ = take_reports(ports, context.run_tag, report);
            Err(e)
        }
    }
}

fn names(components: &[(&'static str, Component)], sim: Engine) -> (String, String) {
    let what = components.iter().map(|(t, _)| *t).collect::<Vec<_>>().join(", ");
    let mut who: Vec<&str> = components.iter().map(|(_, c)| c.process_name(sim)).collect();
    who.dedup();
    (what, who.join(", "))
}

/// Joins the cycle streams until the last cycle is written.
fn join<K: Sink>(
    sink: &mut K,
    ports: &SinkPorts,
    context: SinkContext,
    report: &mut SinkReport,
) -> Result<(), SinkError<K::Error>> {
    let tag = context.run_tag;
    let ack_wakes = topology::stream(topic::RECORDER_ACK).woken_by(false);
    let mut cycles: BTreeMap<u64, Cycle> = BTreeMap::new();
    let mut next = 0u64;
    loop {
        let timeout = if next == 0 { context.patience.startup } else { context.patience.peer };
        let waited = wait_until(ports.waiter, timeout, || -> Result<Option<bool>, SinkError<K::Error>> {
            let rejected = &mut report.rejected;
            sort_in(ports.truths, tag, next, &mut cycles, rejected, |c| &mut c.truth)?;
            sort_in(ports.states, tag, next, &mut cycles, rejected, |c| &mut c.state)?;
            sort_in(ports.sensed, tag, next, &mut cycles, rejected, |c| &mut c.sensed)?;
            sort_in(ports.commands, tag, next, &mut cycles, rejected, |c| &mut c.command)?;
            // A frame sent by a publisher that exits at once reaches only subscribers already
            // connected to it (the controller reports and exits): taking the report streams
            // before the first cycle is written connects them (every peer's publishers exist
            // by then: the simulator starts only once they do).
            if next == 0 {
                take_reports(ports, tag, report)?;
            }
            let mut progressed = None;
            let mut written: Option<FrameHeader> = None;
            loop {
                // In real time a command may never come for a state: once two later states
                // are in, the cycle is written without it — or, if a starved sink's buffers
                // overflowed and lost its frames, counted as lost.
                let give_up = context.realtime && cycles.range(next + 2..).any(|(_, c)| c.truth.is_some());
                let ready = cycles.get(&next).is_some_and(|c| c.complete() || (give_up && c.observed()));
                if !ready && give_up {
                    cycles.remove(&next);
                    report.lost_cycles += 1;
                    next += 1;
                    continue;
                }
                if !ready {
                    break;
                }
                let cycle = cycles.remove(&next).expect("checked");
                let last = cycle.is_last();
                let (Some(truth), Some(state), Some(sensed)) = (cycle.truth, cycle.state, cycle.sensed) else {
                    unreachable!("a ready cycle is observed")
                };
                let record = LogRecord { truth, state, sensed, command: cycle.command };
                sink.record(&record).map_err(SinkError::Sink)?;
                report.written += 1;
                written = Some(record.state.header);
                next += 1;
                progressed = Some(last);
                if last {
                    break;
                }
            }
            // One flush and one acknowledgement for all the cycles this wake-up wrote.
            if let Some(header) = written {
                sink.flush().map_err(SinkError::Sink)?;
                ports.acks.publish(FrameHeader { send_time_ns: ports.waiter.stamp_ns(), ..header }, &ack_wakes)?;
            }
            Ok(progressed)
        });
        let missing = || {
            let missing = cycles.get(&next).map_or_else(
                || {
                    [topic::SIM_STATE, topic::SENSED_STATE, topic::COMMAND]
                        .map(|t| (t, topology::stream(t).producer))
                        .to_vec()
                },
                Cycle::missing,
            );
            names(&missing, context.sim)
        };
        // The wait looks for dead peers whenever it is silent: what times out is alive but stuck.
        match waited {
            Ok(Some(true)) => return Ok(()),
            Ok(Some(false)) => {}
            Ok(None) => {
                let (what, who) = missing();
                return Err(silent(what, next, timeout, who).into());
            }
            Err(SinkError::Peer(PeerError::Transport(e))) => return Err(waiting_for(missing().0, next)(e).into()),
            Err(e) => return Err(e),
        }
    }
}

/// After the last cycle: the controller's and the simulator's rejection counts.
fn wait_for_reports(ports: &SinkPorts, context: SinkContext, report: &mut SinkReport) -> Result<(), PeerError> {
    let last = report.written.saturating_sub(1);
    let what = "rejection report";
    let came = wait_until(ports.waiter, context.patience.peer, || -> Result<Option<()>, TransportError> {
        take_reports(ports, context.run_tag, report)?;
        Ok(reports_missing(report).is_empty().then_some(()))
    })
    .map_err(waiting_for(what, last))?;
    match came {
        Some(()) => Ok(()),
        None => {
            let who: Vec<_> = reports_missing(report).iter().map(|c| c.process_name(context.sim)).collect();
            Err(silent(what, last, context.patience.peer, who.join(", ")))
        }
    }
}
