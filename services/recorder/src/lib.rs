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
use inhand_frames::{COMMAND_FLAG_CLAMPED, COMMAND_FLAG_HELD, FRAME_VERSION};
use inhand_runtime::Run;
use inhand_runtime::exit::{Classify, ExitKind};
use inhand_runtime::peer::PeerError;
use inhand_runtime::sink::ipc::{SinkRun, run_sink};
use inhand_runtime::sink::{Sink, SinkError};

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecorderError {
    #[error(transparent)]
    Peer(#[from] PeerError),
    #[error(transparent)]
    Log(#[from] LogError),
    #[error("{file}: {message}")]
    Output { file: String, message: String },
}

impl Classify for RecorderError {
    fn exit_kind(&self) -> ExitKind {
        match self {
            RecorderError::Peer(e) => e.exit_kind(),
            RecorderError::Log(_) | RecorderError::Output { .. } => ExitKind::Internal,
        }
    }
}

impl From<SinkError<RecorderError>> for RecorderError {
    fn from(e: SinkError<RecorderError>) -> Self {
        match e {
            SinkError::Peer(e) => RecorderError::Peer(e),
            SinkError::Sink(e) => e,
        }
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

/// The recorder as the runtime's sink: each joined cycle goes to the log, the metrics, the
/// plots and the counts.
struct Recorder {
    log: LogWriter,
    metrics: EpisodeMetrics,
    trajectory: plot::Trajectory,
    forces: Forces,
    realtime: Option<summary::RealtimeTally>,
    rejected: summary::Rejected,
}

impl Sink for Recorder {
    type Error = RecorderError;

    fn record(&mut self, record: &LogRecord) -> Result<(), RecorderError> {
        self.log.append(record)?;
        if let Some(command) = &record.command {
            self.metrics.add(&record.truth, command);
            self.trajectory.add(&record.truth, command);
            self.forces.add(&record.sensed, command);
            self.rejected.held_commands += u64::from(command.header.flags & COMMAND_FLAG_HELD != 0);
            self.rejected.clamped_commands += u64::from(command.header.flags & COMMAND_FLAG_CLAMPED != 0);
        }
        if let Some(realtime) = &mut self.realtime {
            realtime.add(&record.truth);
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), RecorderError> {
        Ok(self.log.flush()?)
    }
}

/// The log's header for `run`.
fn log_header(run: &Run) -> LogHeader {
    let episode = &run.episode;
    LogHeader {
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
    }
}

/// Records one episode; the one writer of its `summary.json`.
pub fn run<S: Service>(run: &Run) -> Result<Summary, RecorderError> {
    let started = std::time::Instant::now();
    let episode = &run.episode;
    let header = log_header(run);
    let build = || -> Result<Recorder, RecorderError> {
        std::fs::create_dir_all(&run.out)
            .map_err(|e| RecorderError::Output { file: run.out.display().to_string(), message: e.to_string() })?;
        Ok(Recorder {
            log: LogWriter::create(&run.out.join("episode.log"), &header)?,
            metrics: EpisodeMetrics::new(episode.task, &episode.config.timing),
            trajectory: plot::Trajectory::default(),
            forces: Forces::default(),
            realtime: run.options.realtime.then(summary::RealtimeTally::default),
            rejected: summary::Rejected::default(),
        })
    };
    let SinkRun { sink: recorder, report, result } = run_sink::<S, _>(run, build)?;
    // A peer that fell silent or died fails the episode; what was recorded stands.
    let finished = match result {
        Ok(()) => None,
        Err(SinkError::Sink(e)) => return Err(e),
        Err(SinkError::Peer(e)) => {
            let failure = if matches!(e, PeerError::Silent { .. }) { Failure::Timeout } else { Failure::ComponentDied };
            Some((failure, e))
        }
    };

    // Written in every case: a run that lost a component still leaves its log and summary.
    let Recorder { mut metrics, trajectory, forces, realtime, mut rejected, .. } = recorder;
    rejected.controller_inputs = report.controller_inputs;
    rejected.simulator_commands = report.simulator_commands;
    rejected.recorder_frames = report.rejected;
    let mut outcome = metrics.outcome();
    if let Some((failure, _)) = &finished {
        outcome.failure = Some(*failure);
        outcome.success = false;
    }
    let mut summary = Summary::new(&header, run, outcome, started.elapsed().as_secs_f64());
    summary.rejected = rejected;
    if let Some(mut realtime) = realtime {
        realtime.lost_cycles = report.lost_cycles;
        summary.realtime = Some(realtime.summary(run.options.rate));
    }
    summary.write(&run.out.join("summary.json"))?;
    trajectory.write_svg(&run.out.join("trajectory.svg"), episode)?;
    let title = format!("{} {}: contact force per fingertip", episode.object.name, episode.task.name());
    forces.write_svg(&run.out.join("forces.svg"), &title)?;
    match finished {
        None => Ok(summary),
        Some((_, e)) => Err(e.into()),
    }
}
