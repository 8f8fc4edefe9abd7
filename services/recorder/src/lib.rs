//! The recorder: subscribes to the true state, the sensed state, the ground truth and the
//! commands; writes the episode log as it goes, then `summary.json` and the trajectory plot.
//! It acknowledges every recorded cycle so that the lockstep simulator never outruns it.

mod forces;
mod metrics;
mod percentiles;
mod plot;
mod summary;

pub use forces::Forces;
pub use inhand_runtime::log::{LogContents, LogError, LogHeader, LogRecord, LogWriter, read_log};
pub use metrics::{EpisodeMetrics, Failure, LOST_DISTANCE_M, Outcome};
pub use percentiles::Percentiles;
pub use plot::{Line, TaskLines, Trajectory, overlay_svg, use_embedded_font};
pub use summary::{RealtimeSummary, Rejected, Summary};

use iceoryx2::prelude::Service;
use inhand_frames::validate::RejectCounts;
use inhand_frames::{
    COMMAND_FLAG_CLAMPED, COMMAND_FLAG_HELD, FRAME_VERSION, FrameHeader, GroundTruth, JointCommand, Phase,
    RejectionReport, SimState,
};
use inhand_runtime::exit::{Classify, ExitKind};
use inhand_runtime::stage::{Frame, Receive, wait_until};
use inhand_runtime::transport::{Inbox, RunNode, TransportError, monotonic_ns, topic};
use inhand_runtime::{Component, Run};
use std::collections::BTreeMap;

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecorderError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error(transparent)]
    Log(#[from] LogError),
    #[error("{file}: {message}")]
    Output { file: String, message: String },
    #[error("cycle {seq} incomplete after {seconds} s (missing {missing}): {cause}")]
    PeerSilent { seq: u64, seconds: f64, missing: String, cause: String },
    #[error("cycle {seq} incomplete (missing {missing}): {cause}")]
    PeerDied { seq: u64, missing: String, cause: String },
    #[error("no rejection report from {0} within {1} s after the last cycle")]
    NoReport(String, f64),
}

impl Classify for RecorderError {
    fn exit_kind(&self) -> ExitKind {
        match self {
            RecorderError::Transport(e) => e.exit_kind(),
            RecorderError::Log(_) | RecorderError::Output { .. } => ExitKind::Internal,
            RecorderError::PeerSilent { .. } | RecorderError::NoReport(..) => ExitKind::PeerSilent,
            RecorderError::PeerDied { .. } => ExitKind::PeerDied,
        }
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

    fn missing(&self, sim: inhand_runtime::Engine) -> String {
        let from = |c: Component| c.process_name(sim);
        let parts = [
            (self.state.is_none(), format!("state from {}", from(Component::Simulator))),
            (self.sensed.is_none(), format!("sensed state from {}", from(Component::Noise))),
            (self.command.is_none(), format!("command from {}", from(Component::Controller))),
        ];
        parts.iter().filter(|(m, _)| *m).map(|(_, n)| n.as_str()).collect::<Vec<_>>().join(", ")
    }
}

/// The summary of a log whose recorder died: the metrics over every complete record, the
/// failure `component_died`. Nothing recorded is lost with the recorder: the launcher has
/// this written in its place.
pub fn summary_from_log(path: &std::path::Path, run: &Run) -> Result<Summary, RecorderError> {
    let contents = read_log(path)?;
    let mut metrics = EpisodeMetrics::new(run.episode.task, &run.episode.config.timing);
    for record in &contents.records {
        if let Some(command) = &record.command {
            metrics.add(&record.truth, command);
        }
    }
    let mut outcome = metrics.outcome();
    outcome.failure = Some(Failure::ComponentDied);
    outcome.success = false;
    Ok(Summary::new(&contents.header, run, outcome, 0.0))
}

/// Takes every waiting frame of one stream into its cycle: those of this run, from cycle
/// `next` on (older ones are written already).
fn sort_in<T: Frame>(
    inbox: &impl Receive<T>,
    tag: u64,
    next: u64,
    cycles: &mut BTreeMap<u64, Cycle>,
    put: impl Fn(&mut Cycle, T),
) -> Result<(), TransportError> {
    while let Some(frame) = inbox.take()? {
        let header = frame.header();
        if header.run_tag == tag && header.seq >= next {
            put(cycles.entry(header.seq).or_default(), frame);
        }
    }
    Ok(())
}

/// The rejection reports of the controller and the simulator, as they come.
struct Reports<S: Service> {
    controller: Inbox<S, RejectionReport>,
    simulator: Inbox<S, RejectionReport>,
    rejected: summary::Rejected,
}

impl<S: Service> Reports<S> {
    fn take(&mut self, run_tag: u64) -> Result<(), TransportError> {
        let mine = |r: &RejectionReport| r.header.run_tag == run_tag;
        while let Some(r) = self.controller.take()? {
            if mine(&r) {
                self.rejected.controller_inputs = Some(RejectCounts::from_report(&r));
            }
        }
        while let Some(r) = self.simulator.take()? {
            if mine(&r) {
                self.rejected.simulator_commands = Some(RejectCounts::from_report(&r));
            }
        }
        Ok(())
    }

    fn missing(&self, run: &Run) -> Vec<&'static str> {
        let r = &self.rejected;
        [(r.controller_inputs.is_none(), Component::Controller), (r.simulator_commands.is_none(), Component::Simulator)]
            .into_iter()
            .filter(|(missing, _)| *missing)
            .map(|(_, c)| c.process_name(run.sim()))
            .collect()
    }
}

/// Records one episode; the one writer of its `summary.json`.
pub fn run<S: Service>(run: &Run) -> Result<Summary, RecorderError> {
    let started = std::time::Instant::now();
    let episode = &run.episode;
    let node = RunNode::<S>::for_run(run, Component::Recorder)?;
    let wake = node.wake(Component::Recorder)?;
    let truths = node.inbox::<GroundTruth>(topic::GROUND_TRUTH)?;
    let states = node.inbox::<SimState>(topic::SIM_STATE)?;
    let sensed = node.inbox::<SimState>(topic::SENSED_STATE)?;
    let commands = node.inbox::<JointCommand>(topic::COMMAND)?;
    let mut reports = Reports {
        controller: node.inbox::<RejectionReport>(topic::CONTROLLER_REJECTIONS)?,
        simulator: node.inbox::<RejectionReport>(topic::SIMULATOR_REJECTIONS)?,
        rejected: summary::Rejected::default(),
    };
    let acks = node.outbox::<FrameHeader>(topic::RECORDER_ACK, &[Component::Simulator])?;

    std::fs::create_dir_all(&run.out)
        .map_err(|e| RecorderError::Output { file: run.out.display().to_string(), message: e.to_string() })?;
    let header = LogHeader {
        frame_version: FRAME_VERSION,
        run_id: run.run_id.clone(),
        sim: run.sim().name().to_string(),
        object: episode.object.name.clone(),
        motion: episode.task.name().to_string(),
        pos_noise_m: episode.pos_noise_m,
        force_noise: episode.force_noise_n,
        seed: episode.seed,
        sensing: episode.sensing(),
        config_toml: episode.config.to_toml(),
        object_toml: episode.object.to_toml(),
        gravity: episode.gravity.to_string(),
        gravity_m_s2: episode.gravity.world_m_s2(),
        realtime: run.options.realtime,
        inject_fault: run.options.inject_fault.name(),
        inject_every: run.options.inject_every,
    };
    let mut log = LogWriter::create(&run.out.join("episode.log"), &header)?;
    node.doorbell(Component::Simulator)?.ring()?;
    inhand_runtime::placement::settle();

    let tag = node.run_tag;
    let mut cycles: BTreeMap<u64, Cycle> = BTreeMap::new();
    let mut next = 0u64;
    let mut metrics = EpisodeMetrics::new(episode.task, &episode.config.timing);
    let mut trajectory = plot::Trajectory::default();
    let mut forces = Forces::default();
    let mut realtime = summary::RealtimeTally::default();
    let mut rejected = summary::Rejected::default();
    let realtime_run = run.options.realtime;
    let finished = loop {
        let timeout = if next == 0 { run.startup_timeout() } else { run.peer_timeout() };
        let waited = wait_until(&wake, timeout, || -> Result<Option<bool>, RecorderError> {
            sort_in(&truths, tag, next, &mut cycles, |c, f| c.truth = Some(f))?;
            sort_in(&states, tag, next, &mut cycles, |c, f| c.state = Some(f))?;
            sort_in(&sensed, tag, next, &mut cycles, |c, f| c.sensed = Some(f))?;
            sort_in(&commands, tag, next, &mut cycles, |c, f| c.command = Some(f))?;
            // A frame sent by a publisher that exits at once reaches only subscribers already
            // connected to it (the controller reports and exits): taking the report streams
            // before the first cycle is written connects them (every peer's publishers exist
            // by then: the simulator starts only once they do).
            if next == 0 {
                reports.take(tag)?;
            }
            let mut progressed = None;
            let mut written: Option<FrameHeader> = None;
            loop {
                // In real time a command may never come for a state: once two later states
                // are in, the cycle is written without it — or, if a starved recorder's
                // buffers overflowed and lost its frames, counted as lost.
                let give_up = realtime_run && cycles.range(next + 2..).any(|(_, c)| c.truth.is_some());
                let ready = cycles.get(&next).is_some_and(|c| c.complete() || (give_up && c.observed()));
                if !ready && give_up {
                    cycles.remove(&next);
                    realtime.lost_cycles += 1;
                    next += 1;
                    continue;
                }
                if !ready {
                    break;
                }
                let cycle = cycles.remove(&next).expect("checked");
                let last = cycle.is_last();
                let record = LogRecord {
                    truth: cycle.truth.expect("complete"),
                    state: cycle.state.expect("complete"),
                    sensed: cycle.sensed.expect("complete"),
                    command: cycle.command,
                };
                log.append(&record)?;
                if let Some(command) = &record.command {
                    metrics.add(&record.truth, command);
                    trajectory.add(&record.truth, command);
                    forces.add(&record.sensed, command);
                    rejected.held_commands += u64::from(command.header.flags & COMMAND_FLAG_HELD != 0);
                    rejected.clamped_commands += u64::from(command.header.flags & COMMAND_FLAG_CLAMPED != 0);
                }
                if realtime_run {
                    realtime.add(&record.truth);
                }
                written = Some(record.state.header);
                next += 1;
                progressed = Some(last);
                if last {
                    break;
                }
            }
            // One flush and one acknowledgement for all the cycles this wake-up wrote.
            if let Some(header) = written {
                log.flush()?;
                acks.send(FrameHeader { send_time_ns: monotonic_ns(), ..header })?;
            }
            Ok(progressed)
        });
        let missing = || cycles.get(&next).map_or_else(|| "every frame".to_string(), |c| c.missing(run.sim()));
        // The wait looks for dead peers whenever it is silent: what times out is alive but stuck.
        match waited {
            Ok(Some(true)) => break None,
            Ok(Some(false)) => {}
            Ok(None) => {
                let cause = "a peer is alive but stopped answering".to_string();
                let error =
                    RecorderError::PeerSilent { seq: next, seconds: timeout.as_secs_f64(), missing: missing(), cause };
                break Some((Failure::Timeout, error));
            }
            Err(RecorderError::Transport(e @ TransportError::PeerDied { .. })) => {
                let error = RecorderError::PeerDied { seq: next, missing: missing(), cause: e.to_string() };
                break Some((Failure::ComponentDied, error));
            }
            Err(e) => return Err(e),
        }
    };

    // The counts of the controller and the simulator come after the last cycle; a run that
    // failed takes what has come.
    let mut finished = finished;
    let reported = if finished.is_none() {
        wait_until(&wake, run.peer_timeout(), || -> Result<Option<()>, RecorderError> {
            reports.take(node.run_tag)?;
            Ok(reports.missing(run).is_empty().then_some(()))
        })
    } else {
        reports.take(node.run_tag).map(|()| Some(())).map_err(RecorderError::from)
    };
    match reported {
        Ok(Some(())) => {}
        Ok(None) => {
            let missing = reports.missing(run).join(", ");
            finished = Some((Failure::Timeout, RecorderError::NoReport(missing, run.peer_timeout().as_secs_f64())));
        }
        Err(e) if finished.is_none() => finished = Some((Failure::ComponentDied, e)),
        Err(_) => {}
    }
    rejected.controller_inputs = reports.rejected.controller_inputs;
    rejected.simulator_commands = reports.rejected.simulator_commands;

    // Written in every case: a run that lost a component still leaves its log and summary.
    let mut outcome = metrics.outcome();
    if let Some((failure, _)) = &finished {
        outcome.failure = Some(*failure);
        outcome.success = false;
    }
    let mut summary = Summary::new(&header, run, outcome, started.elapsed().as_secs_f64());
    summary.rejected = rejected;
    if realtime_run {
        summary.realtime = Some(realtime.summary(run.options.rate));
    }
    summary.write(&run.out.join("summary.json"))?;
    trajectory.write_svg(&run.out.join("trajectory.svg"), episode)?;
    let title = format!("{} {}: contact force per fingertip", episode.object.name, episode.task.name());
    forces.write_svg(&run.out.join("forces.svg"), &title)?;
    match finished {
        None => Ok(summary),
        Some((_, e)) => Err(e),
    }
}
