//! inhand's controller as a Python module: `Controller(task, config, preset).step(sensed)`
//! answers a sensed state (the `SimState` frame's bytes, its `#[repr(C)]` layout) with the
//! command the controller process would send (the `JointCommand` frame's bytes), bit for bit:
//! both run `GuardedController::answer`. Only the send and receive stamps, which the transport
//! writes, are not the process's.
//!
//! Beside it: `check_state`, the frame checks every consumer of a sensed state runs, and
//! `Judge`, the recorder's episode metrics step by step (the Gymnasium environment's reward,
//! and its ending on a failure class). `Painter` draws a picture of a run from its frames
//! (the environment's `render`).

mod environment;
mod link;
mod source;

use ::inhand_controller::GuardedController;
use ::inhand_controller::frames::validate::{Rejection, check_state as check};
use ::inhand_controller::frames::{FINGERS, FRAME_VERSION, GroundTruth, JointCommand, Phase, Pose, SimState};
use ::inhand_controller::model::config::{InhandConfig, Preset};
use ::inhand_controller::model::task::Task;
use inhand_metrics::EpisodeMetrics;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyBytes;

/// inhand's controller for one episode, guarded (joint limits, the largest step, a held
/// command for a rejected state).
#[pyclass(module = "inhand_controller")]
struct Controller {
    guarded: GuardedController,
}

#[pymethods]
impl Controller {
    /// `task`: translate-y, rotate-y or figure-eight. `config`: TOML text over the preset's
    /// keys (as `--config` reads), or a whole configuration as JSON (a log header's
    /// `episode.config`); none for the preset's own. `preset`: inhand or paper.
    #[new]
    #[pyo3(signature = (task, config = None, preset = "inhand"))]
    fn new(task: &str, config: Option<&str>, preset: &str) -> PyResult<Self> {
        let (task, config) = episode_of(task, config, preset)?;
        Ok(Self { guarded: GuardedController::for_episode(&config, task) })
    }

    /// The command answering `sensed` (a `SimState` frame's bytes), as a `JointCommand` frame's
    /// bytes; `None` for the episode's last state (phase done). A state that fails the
    /// frame checks (non-finite, out of range) is answered by holding, as the process does.
    fn step<'py>(&mut self, py: Python<'py>, sensed: &[u8]) -> PyResult<Option<Bound<'py, PyBytes>>> {
        let state: SimState = frame(sensed)?;
        Ok(self.guarded.answer(&state).map(|(command, _)| PyBytes::new(py, bytes_of(&command))))
    }

    /// The outer fingers' and the others' force integrals, N·s (thumb, first, middle, ring).
    fn force_integrals_n_s(&self) -> [f64; FINGERS] {
        self.guarded.controller().force_integrals_n_s()
    }
}

/// The task and the configuration the constructors take.
pub(crate) fn episode_of(task: &str, config: Option<&str>, preset: &str) -> PyResult<(Task, InhandConfig)> {
    let preset = match preset {
        "inhand" => Preset::Inhand,
        "paper" => Preset::Paper,
        other => return Err(PyValueError::new_err(format!("preset {other:?} is not one of inhand, paper"))),
    };
    let task = Task::from_name(task).ok_or_else(|| {
        PyValueError::new_err(format!("task {task:?} is not one of translate-y, rotate-y, figure-eight"))
    })?;
    let config = match config {
        None => preset.config(),
        Some(text) if text.trim_start().starts_with('{') => {
            let config: InhandConfig =
                serde_json::from_str(text).map_err(|e| PyValueError::new_err(format!("config (JSON): {e}")))?;
            config.validate().map_err(|e| PyValueError::new_err(format!("config: {e}")))?;
            config
        }
        Some(text) => InhandConfig::from_toml_str_over(preset, text, "config")
            .map_err(|e| PyValueError::new_err(e.to_string()))?,
    };
    Ok((task, config))
}

/// The recorder's metrics of one episode, step by step: give it each cycle's ground truth and
/// the command that answered it, and read the failure class and the tracking error so far.
#[pyclass(module = "inhand_controller")]
struct Judge {
    metrics: EpisodeMetrics,
}

#[pymethods]
impl Judge {
    /// `task` and `config` as `Controller` takes them (the timing decides the phases' windows).
    #[new]
    #[pyo3(signature = (task, config = None, preset = "inhand"))]
    fn new(task: &str, config: Option<&str>, preset: &str) -> PyResult<Self> {
        let (task, config) = episode_of(task, config, preset)?;
        Ok(Self { metrics: EpisodeMetrics::new(task, &config.timing) })
    }

    /// Adds one cycle: the `GroundTruth` frame's bytes and the `JointCommand` frame's bytes.
    fn add(&mut self, truth: &[u8], command: &[u8]) -> PyResult<()> {
        let (truth, command): (GroundTruth, JointCommand) = (frame(truth)?, frame(command)?);
        self.metrics.add(&truth, &command);
        Ok(())
    }

    /// The failure class so far (as `summary.json` names it), or None.
    #[getter]
    fn failure(&self) -> Option<&'static str> {
        self.metrics.failure().map(|f| f.name())
    }

    /// The last manipulate cycle's tracking error over the task's scale, or None before.
    #[getter]
    fn tracking_error_ratio(&self) -> Option<f64> {
        self.metrics.tracking_error_ratio()
    }

    /// Whether the episode so far is a success as the recorder judges it (no failure, the
    /// final error within the bound).
    #[getter]
    fn succeeded(&mut self) -> bool {
        self.metrics.outcome().success
    }

    /// The episode's outcome so far, as `summary.json`'s fields (JSON text).
    fn outcome_json(&mut self) -> PyResult<String> {
        serde_json::to_string(&self.metrics.outcome()).map_err(|e| PyValueError::new_err(e.to_string()))
    }
}

/// The reference object pose of one episode, as inhand's controller derives it: none while
/// grasping, the pose at the release while stabilising, then the task's displacement of
/// where the manipulation began.
#[pyclass(module = "inhand_controller")]
struct Reference {
    reference: ::inhand_controller::ReferencePose,
}

#[pymethods]
impl Reference {
    /// `task` and `config` as `Controller` takes them (the timing decides the phases).
    #[new]
    #[pyo3(signature = (task, config = None, preset = "inhand"))]
    fn new(task: &str, config: Option<&str>, preset: &str) -> PyResult<Self> {
        let (task, config) = episode_of(task, config, preset)?;
        Ok(Self { reference: ::inhand_controller::ReferencePose::new(task, config.timing) })
    }

    /// The reference (palm frame: position, then quaternion x, y, z, w) for a state of
    /// `phase` (the frame's number) at `sim_time_ns` whose object pose is `pose` (the same
    /// seven numbers); the pose itself while grasping, at the end, and for a phase number
    /// that is none (a corrupt frame's).
    fn at(&mut self, phase: u32, sim_time_ns: u64, pose: [f64; 7]) -> [f64; 7] {
        let object =
            Pose { position_m: [pose[0], pose[1], pose[2]], orientation_xyzw: [pose[3], pose[4], pose[5], pose[6]] };
        let reference = Phase::from_raw(phase)
            .and_then(|phase| self.reference.at(phase, sim_time_ns, &object.to_isometry()))
            .map_or(object, |r| Pose::from_isometry(&r));
        let (p, q) = (reference.position_m, reference.orientation_xyzw);
        [p[0], p[1], p[2], q[0], q[1], q[2], q[3]]
    }
}

/// Pictures of one episode from its frames, as `inhand export video` draws them: the hand at
/// the state's joint angles, the object (its true shape) at the ground truth's pose, the
/// contacts and force arrows; on the CPU, the same on every engine.
#[pyclass(module = "inhand_controller")]
struct Painter {
    painter: inhand_picture::Painter,
}

#[pymethods]
impl Painter {
    /// `object` as the command line names it (a preset or an object file).
    #[new]
    #[pyo3(signature = (object = "cylinder", width = inhand_picture::WIDTH, height = inhand_picture::HEIGHT))]
    fn new(object: &str, width: usize, height: usize) -> PyResult<Self> {
        let spec = ::inhand_controller::model::object::ObjectSpec::resolve(object)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let painter = inhand_picture::Painter::new(&spec.shape, width, height)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self { painter })
    }

    /// (width, height) in pixels.
    #[getter]
    fn size(&self) -> (usize, usize) {
        self.painter.size()
    }

    /// The picture of a state, its ground truth and the command that answered it (the frames'
    /// bytes; no command for the last state): height × width × 3 bytes, RGB, row by row.
    #[pyo3(signature = (state, truth, command = None))]
    fn paint<'py>(
        &self,
        py: Python<'py>,
        state: &[u8],
        truth: &[u8],
        command: Option<&[u8]>,
    ) -> PyResult<Bound<'py, PyBytes>> {
        let state: SimState = frame(state)?;
        let truth: GroundTruth = frame(truth)?;
        let command: Option<JointCommand> = command.map(frame).transpose()?;
        let moment = inhand_picture::Moment { state: &state, truth: &truth, command: command.as_ref() };
        let rgb = py.detach(|| self.painter.paint(moment));
        Ok(PyBytes::new(py, &rgb))
    }
}

/// A force plan as Python gets it: directions, magnitudes, centroid.
type Plan = ([[f64; 3]; FINGERS], [f64; FINGERS], [f64; 3]);

/// The paper's contact force planner (eq. 3–5) as inhand's controller runs it: `points` the
/// four contact locations (m, any one frame), `used` which of them take part, `grip_force_n`
/// the mean magnitude wanted, `opposition_blend` 0 for the paper's directions (towards the
/// contacts' centroid). Returns (directions (4 × 3, unit, zero for unused contacts),
/// magnitudes (4, N), the centroid (3,)), or raises ValueError when no plan exists.
#[pyfunction]
#[pyo3(signature = (points, used, grip_force_n, opposition_blend = 0.0))]
fn plan_forces(
    points: [[f64; 3]; FINGERS],
    used: [bool; FINGERS],
    grip_force_n: f64,
    opposition_blend: f64,
) -> PyResult<Plan> {
    let points = points.map(::inhand_controller::nalgebra::Point3::from);
    let plan = ::inhand_controller::plan_forces(&points, &used, grip_force_n, opposition_blend)
        .map_err(|e| PyValueError::new_err(format!("no force plan: {e:?}")))?;
    Ok((
        plan.directions.map(|d| [d.x, d.y, d.z]),
        plan.magnitudes_n,
        [plan.centroid.x, plan.centroid.y, plan.centroid.z],
    ))
}

/// The frame checks of a sensed state (the `SimState` frame's bytes): None when it may be
/// acted on, else what is wrong (`non_finite: FIELD` or `out_of_range: FIELD`).
#[pyfunction]
fn check_state(sensed: &[u8]) -> PyResult<Option<String>> {
    let state: SimState = frame(sensed)?;
    Ok(check(&state).err().map(|rejection| rejection_words(&rejection)))
}

/// A rejection as Python reads it: `non_finite: FIELD`, `out_of_range: FIELD` (the key of
/// the rejection counts, then the field).
fn rejection_words(rejection: &Rejection) -> String {
    match rejection {
        Rejection::NonFinite(field) => format!("non_finite: {field}"),
        Rejection::OutOfRange(field) => format!("out_of_range: {field}"),
        Rejection::OtherRun => "other_run".into(),
        Rejection::Repeat => "repeats".into(),
    }
}

/// A frame read from its bytes. Every field of the frames is a number or an array of them, so
/// any bytes of the right length are a frame (the checks then judge its values).
fn frame<T: Copy>(bytes: &[u8]) -> PyResult<T> {
    if bytes.len() != size_of::<T>() {
        return Err(PyValueError::new_err(format!(
            "{} bytes given, a frame of this type has {}",
            bytes.len(),
            size_of::<T>()
        )));
    }
    // SAFETY: the length is checked; the frames are `#[repr(C)]` plain numbers without
    // padding, valid for every bit pattern; `read_unaligned` needs no alignment.
    Ok(unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) })
}

/// A frame's bytes (`SimState`, `GroundTruth`, `JointCommand`).
fn bytes_of<T: Copy>(frame: &T) -> &[u8] {
    // SAFETY: the frames are `#[repr(C)]` plain numbers without padding: every byte is initialised.
    unsafe { std::slice::from_raw_parts(std::ptr::from_ref(frame).cast::<u8>(), size_of::<T>()) }
}

#[pymodule]
#[pyo3(name = "inhand_controller")]
fn controller_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Controller>()?;
    m.add_class::<Judge>()?;
    m.add_class::<link::Link>()?;
    m.add_class::<environment::Environment>()?;
    m.add_class::<Reference>()?;
    m.add_class::<Painter>()?;
    m.add_function(wrap_pyfunction!(source::serve_simulator, m)?)?;
    m.add("LinkError", m.py().get_type::<link::LinkError>())?;
    m.add_function(wrap_pyfunction!(check_state, m)?)?;
    m.add_function(wrap_pyfunction!(plan_forces, m)?)?;
    m.add("GROUND_TRUTH_SIZE", size_of::<GroundTruth>())?;
    m.add("SUCCESS_ERROR_RATIO", inhand_metrics::SUCCESS_ERROR_RATIO)?;
    m.add("FRAME_VERSION", FRAME_VERSION)?;
    m.add("SIM_STATE_SIZE", size_of::<SimState>())?;
    m.add("OBSERVATION_SIZE", size_of::<environment::Observation>())?;
    m.add("TRUTH_NUMBERS_SIZE", size_of::<environment::TruthNumbers>())?;
    m.add("JOINT_COMMAND_SIZE", size_of::<JointCommand>())?;
    Ok(())
}
