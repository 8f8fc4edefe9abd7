//! `serve_simulator`: a Python engine (the bridge's PyBullet or MuJoCo scene) as a run's
//! simulator, driven by inhand's Rust source loop (`inhand_runtime::source`) over the
//! episode every simulator shares (`inhand_engine::Simulation`): the phases, the frames'
//! headers, the command filter, the recorder's batches and acknowledgements, the handshake
//! and the dead-peer watch are Rust's; the scene only senses, takes targets and steps.
//!
//! The scene is a Python object with `bind(state_address, truth_address)` (called once: where
//! the `SimState` and `GroundTruth` frames it fills live), `sense()` (fills them: joints,
//! fingertips, object pose, ground truth), `command(targets)`, `step()` and
//! `set_object_fixed(fixed)`. An exception in any of them ends the run with its message.

use crate::link::{link_error_of, zeroed};
use ::inhand_controller::frames::{GroundTruth, JOINTS, SimState};
use ::inhand_controller::model::hand::{HandModel, Unreachable};
use ::inhand_controller::model::scenario::Scenario;
use inhand_engine::{Scene, Sensed, Simulation};
use inhand_runtime::exit::{Classify, ExitKind, component_run};
use pyo3::prelude::*;
use std::cell::RefCell;

/// A Python scene, the frames it fills, and its first exception.
struct PyScene {
    scene: Py<PyAny>,
    state: RefCell<Box<SimState>>,
    truth: RefCell<Box<GroundTruth>>,
    fault: RefCell<Option<String>>,
}

impl PyScene {
    fn new(py: Python<'_>, scene: Py<PyAny>) -> PyResult<Self> {
        let this = Self {
            scene,
            state: RefCell::new(Box::new(zeroed())),
            truth: RefCell::new(Box::new(zeroed())),
            fault: RefCell::new(None),
        };
        let addresses = (
            std::ptr::from_ref::<SimState>(&this.state.borrow()) as usize,
            std::ptr::from_ref::<GroundTruth>(&this.truth.borrow()) as usize,
        );
        this.scene.call_method1(py, "bind", addresses)?;
        Ok(this)
    }

    /// Calls the scene's `method`; its exception becomes the scene's fault (the first one is
    /// kept), and once it has one nothing more is called.
    fn call<A: for<'py> pyo3::call::PyCallArgs<'py>>(&self, method: &str, args: A) {
        if self.fault.borrow().is_some() {
            return;
        }
        Python::attach(|py| {
            if let Err(e) = self.scene.call_method1(py, method, args) {
                *self.fault.borrow_mut() = Some(format!("the scene's {method} raised {e}"));
            }
        });
    }
}

/// What a Python scene cannot do: be built by Rust.
#[derive(Debug, thiserror::Error)]
enum PySceneError {
    #[error(transparent)]
    Unreachable(#[from] Unreachable),
    #[error("a Python scene is built by Python")]
    BuiltByPython,
}

impl Scene for PyScene {
    type Error = PySceneError;

    fn for_scenario(_: &Scenario) -> Result<Self, PySceneError> {
        Err(PySceneError::BuiltByPython)
    }

    fn sense(&self) -> Sensed {
        // The scene fills zeroed frames, as fresh samples of shared memory were.
        **self.state.borrow_mut() = zeroed();
        **self.truth.borrow_mut() = zeroed();
        self.call("sense", ());
        let (state, truth) = (self.state.borrow(), self.truth.borrow());
        Sensed {
            joint_angles_rad: state.joint_angles_rad,
            fingertips: state.fingertips,
            object_pose_palm: state.object_pose_palm,
            truth: **truth,
        }
    }

    fn command(&mut self, targets: &[f64; JOINTS]) {
        self.call("command", (targets.to_vec(),));
    }

    fn step(&mut self) {
        self.call("step", ());
    }

    fn set_object_fixed(&mut self, fixed: bool) {
        self.call("set_object_fixed", (fixed,));
    }

    fn fault(&self) -> Option<String> {
        self.fault.borrow().clone()
    }
}

/// Runs one episode of the run that `argv` (the component's command line, as the launcher
/// gives every component) describes, with `scene` as its simulator; returns the cycles
/// stepped; `library`, (name, version), is the physics library the scene steps with, reported
/// into the run's directory for its `summary.json`. Errors are `LinkError`s with their `exit_kind`.
#[pyfunction]
#[pyo3(signature = (process, argv, scene, library = None))]
pub fn serve_simulator(
    py: Python<'_>,
    process: String,
    argv: Vec<String>,
    scene: Py<PyAny>,
    library: Option<(String, String)>,
) -> PyResult<u64> {
    let fail = |kind: ExitKind, message: String| link_error_of(py, kind, message);
    // The name the process's messages carry (the bridge's engine's), leaked once per process.
    let process: &'static str = Box::leak(process.into_boxed_str());
    let run = component_run(process, &argv).map_err(|(kind, message)| fail(kind, message))?;
    if let Some((name, version)) = &library {
        inhand_runtime::provenance::report_engine_library(&run.out, name, version);
    }
    let scenario = Scenario::for_episode(&run.episode).map_err(|e| fail(ExitKind::BadInput, e.to_string()))?;
    let scene = PyScene::new(py, scene)?;
    let limits = HandModel::shadow().joint_limits();
    let report = inhand_runtime::with_service!(run.events(), S => {
        inhand_runtime::source::ipc::run_source::<S, _, PySceneError>(&run.context(), limits, |run_tag| {
            Ok(Simulation::with_scene(scene, &scenario, run_tag))
        })
    })
    .map_err(|e| fail(e.exit_kind(), e.to_string()))?;
    Ok(report.cycles)
}
