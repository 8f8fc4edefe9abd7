//! The recorder: subscribes to the true state, the sensed state, the ground truth and the
//! commands; writes the episode log as it goes, then `summary.json` and the trajectory plot.
//! It acknowledges every recorded cycle so that the lockstep simulator never outruns it.

pub mod log;
pub mod metrics;
pub mod plot;
pub mod summary;

use iceoryx2::prelude::Service;
use inhand_shared::episode::{Episode, RunArgs};
use inhand_shared::frames::{
    COMMAND_FLAG_CLAMPED, COMMAND_FLAG_HELD, FRAME_VERSION, FrameHeader, GroundTruth, JointCommand, Phase, SimState,
};
use inhand_shared::transport::{Component, RunNode, TransportError, monotonic_ns, topic};
use log::{LogError, LogHeader, LogRecord, LogWriter};
use metrics::{EpisodeMetrics, Failure};
use std::collections::BTreeMap;
use summary::Summary;

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecorderError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error(transparent)]
    Log(#[from] LogError),
    #[error("inhand-recorder: {file}: {message}")]
    Output { file: String, message: String },
    #[error("inhand-recorder: cycle {seq} incomplete after {seconds} s (missing {missing}): {cause}")]
    PeerSilent { seq: u64, seconds: f64, missing: String, cause: String },
    #[error("inhand-recorder: cycle {seq} incomplete (missing {missing}): {cause}")]
    PeerDied { seq: u64, missing: String, cause: String },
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

    fn missing(&self, simulator: &str) -> String {
        let parts = [
            (self.state.is_none(), format!("state from {simulator}")),
            (self.sensed.is_none(), "sensed state from inhand-noise".to_string()),
            (self.command.is_none(), "command from inhand-controller".to_string()),
        ];
        parts.iter().filter(|(m, _)| *m).map(|(_, n)| n.as_str()).collect::<Vec<_>>().join(", ")
    }
}

/// The summary of a log whose recorder died: the metrics over every complete record, the
/// failure `component_died`. Nothing recorded is lost with the recorder.
pub fn summary_from_log(path: &std::path::Path, task: inhand_shared::task::Task) -> Result<Summary, RecorderError> {
    let contents = log::read_log(path)?;
    let mut metrics = EpisodeMetrics::new(task);
    for record in &contents.records {
        if let Some(command) = &record.command {
            metrics.add(&record.truth, command);
        }
    }
    let mut outcome = metrics.outcome();
    outcome.failure = Some(Failure::ComponentDied);
    outcome.success = false;
    Ok(Summary::new(&contents.header, outcome, 0.0))
}

/// Records one episode; `sim` names the simulator for the summary.
pub fn run<S: Service>(episode: &Episode, run: &RunArgs, sim: &str) -> Result<Summary, RecorderError> {
    let started = std::time::Instant::now();
    let node = RunNode::<S>::for_run(run, Component::Recorder)?;
    let wake = node.wake(Component::Recorder)?;
    let truths = node.inbox::<GroundTruth>(topic::GROUND_TRUTH)?;
    let states = node.inbox::<SimState>(topic::SIM_STATE)?;
    let sensed = node.inbox::<SimState>(topic::SENSED_STATE)?;
    let commands = node.inbox::<JointCommand>(topic::COMMAND)?;
    let acks = node.outbox::<FrameHeader>(topic::RECORDER_ACK, &[Component::Simulator])?;

    std::fs::create_dir_all(&run.out)
        .map_err(|e| RecorderError::Output { file: run.out.display().to_string(), message: e.to_string() })?;
    let header = LogHeader {
        frame_version: FRAME_VERSION,
        run_id: run.run_id.clone(),
        sim: sim.to_string(),
        object: episode.object.name.clone(),
        motion: episode.task.name().to_string(),
        pos_noise_m: episode.pos_noise_m,
        force_noise: episode.force_noise_n,
        seed: episode.seed,
    };
    let mut log = LogWriter::create(&run.out.join("episode.log"), &header)?;
    node.doorbell(Component::Simulator)?.ring()?;

    let tag = node.run_tag;
    let mut cycles: BTreeMap<u64, Cycle> = BTreeMap::new();
    let mut next = 0u64;
    let mut metrics = EpisodeMetrics::new(episode.task);
    let mut trajectory = plot::Trajectory::default();
    let mut realtime = summary::RealtimeTally::default();
    let mut rejected = summary::Rejected::default();
    let finished = loop {
        let timeout = if next == 0 { run.startup_timeout() } else { run.peer_timeout() };
        let waited = wake.wait_until(timeout, || -> Result<Option<bool>, RecorderError> {
            while let Some(f) = truths.take()? {
                if f.header.run_tag == tag && f.header.seq >= next {
                    cycles.entry(f.header.seq).or_default().truth = Some(f);
                }
            }
            while let Some(f) = states.take()? {
                if f.header.run_tag == tag && f.header.seq >= next {
                    cycles.entry(f.header.seq).or_default().state = Some(f);
                }
            }
            while let Some(f) = sensed.take()? {
                if f.header.run_tag == tag && f.header.seq >= next {
                    cycles.entry(f.header.seq).or_default().sensed = Some(f);
                }
            }
            while let Some(f) = commands.take()? {
                if f.header.run_tag == tag && f.header.seq >= next {
                    cycles.entry(f.header.seq).or_default().command = Some(f);
                }
            }
            let mut progressed = None;
            loop {
                // In real time a command may never come for a state: once two later states
                // are in, the cycle is written without it — or, if a starved recorder's
                // buffers overflowed and lost its frames, counted as lost.
                let give_up = run.realtime && cycles.range(next + 2..).any(|(_, c)| c.truth.is_some());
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
                    rejected.held_commands += u64::from(command.header.flags & COMMAND_FLAG_HELD != 0);
                    rejected.clamped_commands += u64::from(command.header.flags & COMMAND_FLAG_CLAMPED != 0);
                }
                if run.realtime {
                    realtime.add(&record.truth);
                }
                acks.send(FrameHeader { send_time_ns: monotonic_ns(), ..record.state.header })?;
                next += 1;
                progressed = Some(last);
                if last {
                    break;
                }
            }
            Ok(progressed)
        });
        let missing = || {
            cycles
                .get(&next)
                .map_or_else(|| "every frame".to_string(), |c| c.missing(Component::Simulator.process_name(run.sim)))
        };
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
            Err(RecorderError::Transport(e @ TransportError::PeerDied(_))) => {
                let error = RecorderError::PeerDied { seq: next, missing: missing(), cause: e.to_string() };
                break Some((Failure::ComponentDied, error));
            }
            Err(e) => return Err(e),
        }
    };

    // Written in every case: a run that lost a component still leaves its log and summary.
    let mut outcome = metrics.outcome();
    if let Some((failure, _)) = &finished {
        outcome.failure = Some(*failure);
        outcome.success = false;
    }
    let mut summary = Summary::new(&header, outcome, started.elapsed().as_secs_f64());
    summary.rejected = rejected;
    if run.realtime {
        summary.realtime = Some(realtime.summary(run.rate));
    }
    summary.write(&run.out.join("summary.json"))?;
    trajectory.write_svg(&run.out.join("trajectory.svg"), episode)?;
    match finished {
        None => Ok(summary),
        Some((_, e)) => Err(e),
    }
}
