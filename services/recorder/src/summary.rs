//! `summary.json`: what the episode was (sim, object, motion, noise, seed), its outcome and
//! metrics, the wall time, and what the components rejected.

use super::RecorderError;
use super::percentiles::Percentiles;
use inhand_frames::GroundTruth;
use inhand_frames::validate::RejectCounts;
use inhand_metrics::{JointMargins, Outcome};
use inhand_model::config::{Preset, Reference, SensingConfig};
use inhand_model::gravity::Gravity;
use inhand_runtime::log::LogHeader;
use inhand_runtime::provenance::{Provenance, Versions, reported_engine_library};
use inhand_runtime::{Run, RunOptions};
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub sim: String,
    /// Who answered the sensed states: inhand, python:MODULE:CLASS or external.
    #[serde(default)]
    pub controller: String,
    pub object: String,
    pub motion: String,
    pub pos_noise_m: f64,
    pub force_noise: f64,
    pub seed: u64,
    /// The controller: its preset, the `--config` file over it, and the reference's shape.
    #[serde(default = "default_preset")]
    pub preset: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub config_file: Option<String>,
    #[serde(default = "default_reference")]
    pub reference: String,
    /// The tactile sensor modelled: its preset (`--sensor`), if one was named, and the
    /// `[sensing]` table the noise injector ran (the white noise's σ included).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor: Option<String>,
    #[serde(default)]
    pub sensing: SensingConfig,
    /// Where gravity pointed (`--gravity`: a name or a vector) and its world vector, m/s².
    #[serde(default = "default_gravity")]
    pub gravity: String,
    #[serde(default = "default_gravity_vector")]
    pub gravity_m_s2: [f64; 3],
    #[serde(flatten)]
    pub outcome: Outcome,
    /// Per joint, by name: the share of cycles within 0.02 rad of a limit and the smallest
    /// margin (rad), from the measured angles of every answered cycle.
    #[serde(default)]
    pub joint_margins: JointMargins,
    /// Wall time of the run: the recorder's, from its start to its summary.
    pub wall_s: f64,
    /// With `--realtime` only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub realtime: Option<RealtimeSummary>,
    /// Bad frames rejected on the way, and commands the guard changed.
    #[serde(default)]
    pub rejected: Rejected,
    /// The run's options as given, whole (the fields above name what they resolved to).
    #[serde(default)]
    pub options: RunOptions,
    /// The build, the engine's library and the configuration's hash.
    #[serde(default)]
    pub provenance: Provenance,
}

/// What the components refused or changed (frames of another run, repeats, non-finite or
/// out-of-range values), as each counted it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Rejected {
    /// Commands the controller sent holding its last targets, its input having been rejected.
    pub held_commands: u64,
    /// Commands the guard clamped to the joint limits or the maximum step.
    pub clamped_commands: u64,
    /// The controller's count of rejected sensed states (`null`: its report never came).
    pub controller_inputs: Option<RejectCounts>,
    /// The simulator's count of rejected commands.
    pub simulator_commands: Option<RejectCounts>,
    /// The recorder's count of frames it did not record: another run's, or a cycle's repeat.
    #[serde(default)]
    pub recorder_frames: RejectCounts,
}

/// How real-time stepping went: the simulator's counts and each step's start after its tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RealtimeSummary {
    pub rate_hz: f64,
    pub steps: u64,
    /// Steps that started a whole period or more late, and their share of all steps.
    pub deadline_misses: u64,
    pub deadline_miss_rate: f64,
    /// Commands that arrived after the step they answered had been taken without them.
    pub late_commands: u64,
    /// Steps taken with an older command than the one answering the previous state.
    pub stale_steps: u64,
    /// Cycles the recorder lost: starved, its subscriber buffers overflowed (the simulator
    /// never waits for it in real time).
    pub lost_cycles: u64,
    /// Lateness of each step's start after its wall-clock tick.
    pub jitter_p50_us: f64,
    pub jitter_p99_us: f64,
    pub jitter_max_us: f64,
}

/// Collects [`RealtimeSummary`] from the ground truth of each recorded step.
#[derive(Debug, Default)]
pub struct RealtimeTally {
    lateness_ns: Vec<u64>,
    last: Option<GroundTruth>,
    pub lost_cycles: u64,
}

impl RealtimeTally {
    pub fn add(&mut self, truth: &GroundTruth) {
        self.lateness_ns.push(truth.step_lateness_ns);
        self.last = Some(*truth);
    }

    pub fn summary(mut self, rate_hz: f64) -> RealtimeSummary {
        let jitter = Percentiles::of_ns(&mut self.lateness_ns);
        let steps = jitter.n as u64;
        // The simulator's counts are running totals: the last step has them all.
        let (misses, late, stale) =
            self.last.map_or((0, 0, 0), |t| (t.deadline_misses, t.late_commands, t.stale_steps));
        RealtimeSummary {
            rate_hz,
            steps,
            deadline_misses: misses.into(),
            deadline_miss_rate: if steps > 0 { misses as f64 / steps as f64 } else { 0.0 },
            late_commands: late.into(),
            stale_steps: stale.into(),
            lost_cycles: self.lost_cycles,
            jitter_p50_us: jitter.p50_us,
            jitter_p99_us: jitter.p99_us,
            jitter_max_us: jitter.max_us,
        }
    }
}

fn default_preset() -> String {
    Preset::Inhand.name().into()
}

fn default_gravity() -> String {
    Gravity::Axis.to_string()
}

fn default_gravity_vector() -> [f64; 3] {
    Gravity::Axis.world_m_s2()
}

fn default_reference() -> String {
    Reference::Ramp.name().into()
}

impl Summary {
    /// The summary of the episode the log `header` describes, run as `run` says.
    pub fn new(header: &LogHeader, run: &Run, outcome: Outcome, wall_s: f64) -> Self {
        let settings = &run.options.episode.settings;
        Self {
            sim: header.sim.clone(),
            controller: run.options.controller.to_string(),
            object: header.object.clone(),
            motion: header.motion.clone(),
            pos_noise_m: header.pos_noise_m,
            force_noise: header.force_noise,
            seed: header.seed,
            preset: settings.preset.name().into(),
            config_file: settings.config.as_ref().map(|c| c.display().to_string()),
            reference: run.episode.task.reference(&run.episode.config.timing).name().into(),
            sensor: settings.sensor.map(|s| s.name().to_string()),
            sensing: header.sensing.clone(),
            gravity: settings.gravity.to_string(),
            gravity_m_s2: settings.gravity.world_m_s2(),
            outcome,
            joint_margins: JointMargins::new(),
            wall_s,
            realtime: None,
            rejected: Rejected::default(),
            options: run.options.clone(),
            provenance: Provenance {
                versions: Versions { engine: reported_engine_library(&run.out), ..header.provenance.versions.clone() },
                ..header.provenance.clone()
            },
        }
    }

    pub fn write(&self, path: &Path) -> Result<(), RecorderError> {
        let text = serde_json::to_string_pretty(self).expect("summary serialises");
        std::fs::write(path, text + "\n")
            .map_err(|e| RecorderError::Output { file: path.display().to_string(), message: e.to_string() })
    }

    pub fn read(path: &Path) -> Result<Self, RecorderError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| RecorderError::Output { file: file.clone(), message: e.to_string() })?;
        serde_json::from_str(&text).map_err(|e| RecorderError::Output { file, message: e.to_string() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use inhand_metrics::Failure;

    #[test]
    fn a_summary_reads_back_also_when_the_episode_was_cut_short() {
        let run = RunOptions { run_id: Some("t".into()), ..RunOptions::default() }.resolve().unwrap();
        let header = LogHeader::of(&run);
        let outcome = Outcome {
            success: false,
            failure: Some(Failure::ComponentDied),
            final_error_ratio: f64::NAN,
            max_tracking_error_ratio: 0.01,
            rms_tracking_error_ratio: 0.005,
            cycles: 120,
            sim_time_s: 0.12,
            orientation_drift_rad: None,
            max_orientation_drift_rad: None,
            translation_drift_m: None,
            max_translation_drift_m: None,
            contacts_lost: 0,
            max_grip_n: 1.5,
            hold_sag_m: None,
        };
        let summary = Summary::new(&header, &run, outcome, 0.2);
        let file = std::env::temp_dir().join(format!("inhand-summary-{}.json", std::process::id()));
        summary.write(&file).unwrap();
        let back = Summary::read(&file).unwrap();
        std::fs::remove_file(&file).unwrap();
        assert!(back.outcome.final_error_ratio.is_nan());
        let known =
            |s: &Summary| Summary { outcome: Outcome { final_error_ratio: 0.0, ..s.outcome.clone() }, ..s.clone() };
        assert_eq!(known(&back), known(&summary));
    }
}
