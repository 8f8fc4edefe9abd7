//! The recorder: subscribes to the true state, the sensed state, the ground truth and the
//! commands; writes the episode log as it goes, then `summary.json` and the trajectory plot.
//! It acknowledges every recorded cycle so that the lockstep simulator never outruns it.

mod forces;
mod margins;
mod percentiles;
mod plot;
mod summary;

pub use forces::Forces;
pub use inhand_metrics::{
    EpisodeMetrics, Failure, JointMargins, LOST_DISTANCE_M, Outcome, SUCCESS_ERROR_RATIO, worst_joint,
};
pub use inhand_runtime::log::{LogContents, LogError, LogHeader, LogRecord, LogWriter, read_log};
pub use margins::Margins;
pub use percentiles::Percentiles;
pub use plot::{Line, TaskLines, Trajectory, overlay_svg, use_embedded_font};
pub use summary::{RealtimeSummary, Rejected, Summary};

use iceoryx2::prelude::Service;
use inhand_frames::{COMMAND_FLAG_CLAMPED, COMMAND_FLAG_HELD};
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
    let mut margins = Margins::default();
    for record in &contents.records {
        if let Some(command) = &record.command {
            metrics.add(&record.truth, command);
            margins.add(&record.state);
        }
    }
    let mut outcome = metrics.outcome();
    outcome.failure = Some(Failure::ComponentDied);
    outcome.success = false;
    let mut summary = Summary::new(&contents.header, run, outcome, 0.0);
    summary.joint_margins = margins.by_joint();
    Ok(summary)
}

/// The recorder as the runtime's sink: each joined cycle goes to the log, the metrics, the
/// plots and the counts.
pub struct Recorder {
    /// The log's header, which the summary repeats.
    header: LogHeader,
    log: LogWriter,
    metrics: EpisodeMetrics,
    trajectory: plot::Trajectory,
    forces: Forces,
    margins: Margins,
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
            self.margins.add(&record.state);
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

impl Recorder {
    /// The recorder of `run`, its log at `log` (created, with the run's header).
    pub fn create(run: &Run, log: &std::path::Path) -> Result<Self, RecorderError> {
        let episode = &run.episode;
        let header = LogHeader::of(run);
        Ok(Recorder {
            log: LogWriter::create(log, &header)?,
            header,
            metrics: EpisodeMetrics::new(episode.task, &episode.config.timing),
            trajectory: plot::Trajectory::default(),
            forces: Forces::default(),
            margins: Margins::default(),
            realtime: run.options.realtime.then(summary::RealtimeTally::default),
            rejected: summary::Rejected::default(),
        })
    }
}

/// Records one episode; the one writer of its `summary.json`.
pub fn run<S: Service>(run: &Run) -> Result<Summary, RecorderError> {
    let started = std::time::Instant::now();
    let episode = &run.episode;
    let build = || -> Result<Recorder, RecorderError> {
        std::fs::create_dir_all(&run.out)
            .map_err(|e| RecorderError::Output { file: run.out.display().to_string(), message: e.to_string() })?;
        Recorder::create(run, &run.out.join("episode.log"))
    };
    let SinkRun { sink: recorder, report, result } = run_sink::<S, _>(&run.context(), build)?;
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
    let Recorder { header, mut metrics, trajectory, forces, margins, realtime, mut rejected, .. } = recorder;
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
    summary.joint_margins = margins.by_joint();
    if let Some(mut realtime) = realtime {
        realtime.lost_cycles = report.lost_cycles;
        summary.realtime = Some(realtime.summary(run.options.rate));
    }
    summary.write(&run.out.join("summary.json"))?;
    trajectory.write_svg(&run.out.join("trajectory.svg"), episode)?;
    let title = format!("{} {}: contact force per fingertip", episode.object.name, episode.task.name());
    forces.write_svg(&run.out.join("forces.svg"), &title)?;
    let title = format!("{} {}: each joint's distance to its nearer limit", episode.object.name, episode.task.name());
    margins.write_svg(&run.out.join("margins.svg"), &title)?;
    match finished {
        None => Ok(summary),
        Some((_, e)) => Err(e.into()),
    }
}

#[cfg(test)]
mod tests {
    //! The recorder as a sink, driven by the runtime's loop in memory: every cycle of its run
    //! recorded in order (a corrupt frame verbatim: it is evidence), another run's frames and
    //! repeats counted and never recorded, a silent or dead peer named with the cycle it owed,
    //! and the episode's end with both rejection reports.
    use super::*;
    use inhand_frames::component::Component;
    use inhand_frames::validate::RejectCounts;
    use inhand_frames::{
        FINGERS, FrameHeader, GroundTruth, JOINTS, JointCommand, Phase, Pose, RejectionReport, SimState,
    };
    use inhand_runtime::memory::{MemorySinkRun, SinkInputs, run_sink_in_memory};
    use inhand_runtime::run::run_tag;
    use inhand_runtime::{EpisodeArgs, RunOptions};

    const RUN: &str = "unit";
    const CYCLES: u64 = 40;

    fn header(seq: u64, tag: u64) -> FrameHeader {
        let phase = if seq + 1 == CYCLES { Phase::Done } else { Phase::Grasp };
        FrameHeader { seq, run_tag: tag, phase: phase as u32, ..FrameHeader::ZERO }
    }

    fn truth(seq: u64, tag: u64) -> GroundTruth {
        GroundTruth { header: header(seq, tag), object_fixed: 1, ..GroundTruth::ZERO }
    }

    fn state(seq: u64, tag: u64) -> SimState {
        let tip = inhand_frames::FingertipContact {
            location_palm_m: [0.0, -0.05, 0.1],
            force_n: 0.5,
            in_contact: 1,
            _reserved: 0,
        };
        SimState {
            header: header(seq, tag),
            joint_angles_rad: [0.1; JOINTS],
            fingertips: [tip; FINGERS],
            object_pose_palm: Pose::IDENTITY,
            tactile_time_ns: 0,
            pose_time_ns: 0,
        }
    }

    fn command(seq: u64, tag: u64) -> JointCommand {
        JointCommand {
            header: header(seq, tag),
            target_joint_angles_rad: [0.1; JOINTS],
            reference_pose_palm: Pose::IDENTITY,
            planned_force_n: [0.5; 4],
        }
    }

    fn report(tag: u64) -> RejectionReport {
        RejectCounts::default().to_report(FrameHeader { run_tag: tag, ..header(CYCLES - 1, tag) })
    }

    /// A whole episode's frames of the run (no command answers the last state).
    fn episode() -> SinkInputs {
        let tag = run_tag(RUN);
        SinkInputs {
            truths: (0..CYCLES).map(|k| truth(k, tag)).collect(),
            states: (0..CYCLES).map(|k| state(k, tag)).collect(),
            sensed: (0..CYCLES).map(|k| state(k, tag)).collect(),
            commands: (0..CYCLES - 1).map(|k| command(k, tag)).collect(),
            controller_rejections: vec![report(tag)],
            simulator_rejections: vec![report(tag)],
        }
    }

    /// Records `inputs` into a fresh log; returns the run and the log's records.
    fn record(inputs: SinkInputs, dead: &[Component]) -> (MemorySinkRun<RecorderError>, Vec<LogRecord>) {
        let dir = std::env::temp_dir().join(format!(
            "inhand-recorder-unit-{}-{:?}",
            std::process::id(),
            std::thread::current().id()
        ));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let run =
            RunOptions::lockstep(EpisodeArgs::default(), RUN, dir.to_str().expect("utf-8")).resolve().expect("valid");
        let path = dir.join("episode.log");
        let mut recorder = Recorder::create(&run, &path).expect("recorder");
        let done = run_sink_in_memory(&mut recorder, inputs, run_tag(RUN), false, dead);
        drop(recorder);
        let records = read_log(&path).expect("readable log").records;
        std::fs::remove_dir_all(&dir).expect("clean up");
        (done, records)
    }

    #[test]
    fn every_cycle_is_recorded_in_order_and_acknowledged_then_the_reports_come() {
        let (done, records) = record(episode(), &[]);
        assert!(done.result.is_ok(), "{:?}", done.result);
        let seqs: Vec<u64> = records.iter().map(|r| r.state.header.seq).collect();
        assert_eq!(seqs, (0..CYCLES).collect::<Vec<_>>());
        assert!(records.last().expect("records").command.is_none(), "the last state has no answer");
        assert_eq!(done.acks.last().expect("acks").seq, CYCLES - 1);
        assert_eq!(done.report.controller_inputs, Some(RejectCounts::default()));
        assert_eq!(done.report.rejected, RejectCounts::default());
    }

    #[test]
    fn a_corrupt_frame_is_recorded_as_it_came() {
        let mut inputs = episode();
        inputs.sensed[3].fingertips[0].force_n = f64::NAN;
        let (done, records) = record(inputs, &[]);
        assert!(done.result.is_ok(), "{:?}", done.result);
        assert!(records[3].sensed.fingertips[0].force_n.is_nan());
        assert_eq!(records.len() as u64, CYCLES);
    }

    #[test]
    fn another_runs_frames_and_repeats_are_counted_never_recorded() {
        let mut inputs = episode();
        let other = !run_tag(RUN);
        inputs.commands.insert(2, JointCommand { target_joint_angles_rad: [9.0; JOINTS], ..command(2, other) });
        inputs.sensed.insert(5, state(5, other));
        inputs.controller_rejections.insert(0, report(other));
        inputs.states.insert(7, state(7, run_tag(RUN)));
        let (done, records) = record(inputs, &[]);
        assert!(done.result.is_ok(), "{:?}", done.result);
        assert_eq!((done.report.rejected.other_run, done.report.rejected.repeats), (3, 1));
        assert!(records.iter().all(|r| r.command.is_none_or(|c| c.target_joint_angles_rad[0] == 0.1)));
        assert_eq!(records.len() as u64, CYCLES);
    }

    #[test]
    fn a_silent_controller_is_named_with_the_cycle_it_owes() {
        let mut inputs = episode();
        inputs.commands.truncate(6);
        let (done, records) = record(inputs, &[]);
        let Err(SinkError::Peer(PeerError::Silent { what, seq, who, .. })) = &done.result else {
            panic!("{:?}", done.result)
        };
        assert_eq!((what.as_str(), *seq, who.as_str()), ("command", 6, "inhand-controller"));
        assert_eq!(records.len(), 6, "everything before the silence is in the log");
    }

    #[test]
    fn a_missing_report_after_the_last_cycle_is_named() {
        let mut inputs = episode();
        inputs.simulator_rejections.clear();
        let (done, records) = record(inputs, &[]);
        let Err(SinkError::Peer(PeerError::Silent { what, who, .. })) = &done.result else {
            panic!("{:?}", done.result)
        };
        assert_eq!((what.as_str(), who.as_str()), ("rejection report", "inhand-sim-rapier"));
        assert_eq!(records.len() as u64, CYCLES);
        assert!(done.report.controller_inputs.is_some());
    }

    #[test]
    fn a_dead_noise_injector_is_named() {
        let mut inputs = episode();
        inputs.sensed.truncate(4);
        let (done, _) = record(inputs, &[Component::Noise]);
        let Err(SinkError::Peer(e @ PeerError::Died { seq: 4, .. })) = &done.result else {
            panic!("{:?}", done.result)
        };
        assert!(e.to_string().starts_with("inhand-noise died"), "{e}");
        assert!(done.waited <= inhand_runtime::stage::DEAD_PEER_CHECK);
    }
}
