//! `Link`: the controller's side of a run, as inhand's Rust runtime speaks it
//! (`inhand_runtime::stage::link`), for Python: the Python controller process and the
//! Gymnasium environment. The lockstep rules, the frame checks, the dead-peer watch and the
//! waits on the run's events (futexes, or sockets beside a Python bridge) are all Rust's.
//!
//! The frames cross as memory: `state_address` holds the last state
//! taken, valid until the next `next_state`; the caller fills the command at
//! `command_address` (targets, reference pose, planned forces) and calls `answer`.

use ::inhand_controller::frames::{GroundTruth, JointCommand, Phase, SimState};
use inhand_runtime::Engine;
use inhand_runtime::exit::{Classify, ExitKind};
use inhand_runtime::peer::PeerError;
use inhand_runtime::ports::Patience;
use inhand_runtime::service::{Events, FutexIpc, SocketIpc};
use inhand_runtime::stage::link::ControllerLink;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use std::time::Duration;

pyo3::create_exception!(
    inhand_controller,
    LinkError,
    PyRuntimeError,
    "The run's link failed: a peer died, fell silent or never came up, or the transport failed. `exit_kind` names the kind as the components' exit statuses do (peer_died, peer_silent, peers_not_up, layout_mismatch, internal)."
);

/// How long a wait for the first state runs before the caller's `started` is asked again.
const STARTED_CHECK: Duration = Duration::from_millis(200);

enum Links {
    Futex(ControllerLink<FutexIpc>),
    Socket(ControllerLink<SocketIpc>),
}

macro_rules! on_link {
    ($links:expr, $l:ident => $body:expr) => {
        match $links {
            Links::Futex($l) => $body,
            Links::Socket($l) => $body,
        }
    };
}

/// Lets a wait release the GIL: the link stays on this thread (`detach` runs the closure on
/// the calling thread), it only may not be touched from Python meanwhile, which `&mut` ensures.
struct OnThisThread<T>(T);
// SAFETY: see above; the value never leaves the thread that made it.
unsafe impl<T> Send for OnThisThread<T> {}

/// A frame of zeros: the frames are `#[repr(C)]` plain numbers, valid for every bit pattern.
pub(crate) fn zeroed<T: Copy>() -> T {
    // SAFETY: see above.
    unsafe { std::mem::zeroed() }
}

/// A `LinkError` of `kind` (its `exit_kind`) saying `message`.
pub(crate) fn link_error_of(py: Python<'_>, kind: ExitKind, message: impl Into<String>) -> PyErr {
    let err = LinkError::new_err(message.into());
    let _ = err.value(py).setattr("exit_kind", kind.name());
    err
}

fn link_error(py: Python<'_>, e: &PeerError) -> PyErr {
    link_error_of(py, e.exit_kind(), e.to_string())
}

/// The controller's link to run `run_id` on engine `sim`.
#[pyclass(module = "inhand_controller", unsendable)]
pub struct Link {
    links: Option<Links>,
    state: Box<SimState>,
    truth: Option<GroundTruth>,
    command: Box<JointCommand>,
    /// The run's loop core and this thread's own cores, while the hand-overs are pinned.
    pinned: Option<(usize, libc::cpu_set_t)>,
}

/// This thread's cores.
fn own_cores() -> Option<libc::cpu_set_t> {
    // SAFETY: a zeroed cpu_set_t is a valid set for sched_getaffinity to fill in.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        (libc::sched_getaffinity(0, size_of::<libc::cpu_set_t>(), &mut set) == 0).then_some(set)
    }
}

impl Link {
    /// The last state taken.
    pub(crate) fn state(&self) -> &SimState {
        &self.state
    }

    /// Its ground truth, when the link reads it and it came.
    pub(crate) fn truth(&self) -> Option<&GroundTruth> {
        self.truth.as_ref()
    }

    /// The command `answer` sends.
    pub(crate) fn command(&self) -> &JointCommand {
        &self.command
    }

    pub(crate) fn command_mut(&mut self) -> &mut JointCommand {
        &mut self.command
    }

    fn links(&mut self) -> PyResult<&mut Links> {
        self.links.as_mut().ok_or_else(|| PyRuntimeError::new_err("the link is closed"))
    }
}

#[pymethods]
impl Link {
    /// Joins run `run_id` as its controller. `sim` names the engine (rapier, mujoco,
    /// pybullet, mujoco-py); `events` (futex, socket) the run's wake-ups, by default futexes
    /// as the launcher's. With `truth`, each state's ground truth is read too
    /// (the environment's `info`; never a controller's).
    #[new]
    #[pyo3(signature = (run_id, sim, peer_timeout_s, startup_timeout_s, truth = false, events = None))]
    pub(crate) fn new(
        py: Python<'_>,
        run_id: &str,
        sim: &str,
        peer_timeout_s: f64,
        startup_timeout_s: f64,
        truth: bool,
        events: Option<&str>,
    ) -> PyResult<Self> {
        let engine = Engine::ALL
            .into_iter()
            .find(|e| e.name() == sim)
            .ok_or_else(|| PyValueError::new_err(format!("sim {sim:?} is not an engine of inhand")))?;
        let events = match events {
            None | Some("futex") => Events::Futex,
            Some("socket") => Events::Socket,
            Some(other) => return Err(PyValueError::new_err(format!("events {other:?} is not one of futex, socket"))),
        };
        let seconds = |s: f64, what: &str| {
            Duration::try_from_secs_f64(s).map_err(|_| PyValueError::new_err(format!("{what} {s}: not a duration")))
        };
        let patience = Patience {
            startup: seconds(startup_timeout_s, "startup_timeout_s")?,
            peer: seconds(peer_timeout_s, "peer_timeout_s")?,
        };
        let links = match events {
            Events::Futex => ControllerLink::open(run_id, engine, patience, truth).map(Links::Futex),
            Events::Socket => ControllerLink::open(run_id, engine, patience, truth).map(Links::Socket),
        }
        .map_err(|e| link_error(py, &e))?;
        Ok(Self {
            links: Some(links),
            state: Box::new(zeroed()),
            truth: None,
            command: Box::new(zeroed()),
            pinned: None,
        })
    }

    /// Waits for this run's next sensed state and holds it (`state_address`). Returns what
    /// the frame checks found (`non_finite: FIELD`, `out_of_range: FIELD`; counted as
    /// rejected), or None when it may be acted on. `started`, a callable, is asked every
    /// 200 ms while the first state is awaited: when it returns False (the run's launcher
    /// ended), the wait ends with a LinkError.
    #[pyo3(signature = (started = None))]
    pub(crate) fn next_state(&mut self, py: Python<'_>, started: Option<Bound<'_, PyAny>>) -> PyResult<Option<String>> {
        loop {
            let first = self.processed()? == 0;
            let slice = started.as_ref().filter(|_| first).map(|_| STARTED_CHECK);
            let links = OnThisThread(self.links()?);
            let taken = py
                .detach(move || {
                    let links = links;
                    OnThisThread(on_link!(links.0, l => l.next_state(slice)))
                })
                .0
                .map_err(|e| link_error(py, &e))?;
            if let Some(taken) = taken {
                if let Some((_, own)) = &self.pinned {
                    // SAFETY: sched_setaffinity of this thread to the set it had.
                    unsafe { libc::sched_setaffinity(0, size_of::<libc::cpu_set_t>(), own) };
                }
                *self.state = taken.state;
                self.truth = taken.truth;
                return Ok(taken.problem.map(|r| crate::rejection_words(&r)));
            }
            if let Some(started) = &started
                && !started.call0()?.is_truthy()?
            {
                return Err(link_error_of(py, ExitKind::Internal, "the run ended before its first state"));
            }
        }
    }

    /// Where the last state taken is (a `SimState` frame), valid until the next `next_state`.
    #[getter]
    fn state_address(&self) -> usize {
        std::ptr::from_ref::<SimState>(&self.state) as usize
    }

    /// Where the command to send is written (a `JointCommand` frame) before `answer`.
    #[getter]
    fn command_address(&mut self) -> usize {
        std::ptr::from_mut::<JointCommand>(&mut self.command) as usize
    }

    /// The last state's frame, as bytes.
    pub(crate) fn state_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, crate::bytes_of(&*self.state))
    }

    /// Its ground truth's frame, as bytes, or None.
    pub(crate) fn truth_bytes<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyBytes>> {
        self.truth.as_ref().map(|truth| PyBytes::new(py, crate::bytes_of(truth)))
    }

    /// The last command sent (or being written), as bytes.
    pub(crate) fn command_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, crate::bytes_of(&*self.command))
    }

    /// Whether the last state is the episode's last (phase done): no command answers it;
    /// call `finish`.
    #[getter]
    fn done(&self) -> bool {
        self.state.header.phase() == Some(Phase::Done)
    }

    /// Sends the command at `command_address` in answer to the last state, with `flags`
    /// (held, clamped); its header's cycle, time, run and stamps are set here.
    #[pyo3(signature = (flags = 0))]
    pub(crate) fn answer(&mut self, py: Python<'_>, flags: u32) -> PyResult<()> {
        if let Some((core, _)) = self.pinned {
            let _ = inhand_runtime::placement::pin(0, core);
        }
        self.command.header.flags = flags;
        let command = *self.command;
        let links = self.links()?;
        on_link!(links, l => l.answer(command)).map_err(|e| link_error(py, &e))
    }

    /// After the last state: the rejection counts, to the recorder.
    pub(crate) fn finish(&mut self, py: Python<'_>) -> PyResult<()> {
        let links = self.links()?;
        on_link!(links, l => l.finish()).map_err(|e| link_error(py, &e))
    }

    /// The rejection counts so far, by reason (as `summary.json`'s `rejected` names them).
    fn counts<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let links = self.links()?;
        let counts = on_link!(links, l => l.rejected());
        let dict = PyDict::new(py);
        for (key, value) in [
            ("other_run", counts.other_run),
            ("repeats", counts.repeats),
            ("non_finite", counts.non_finite),
            ("out_of_range", counts.out_of_range),
            ("gaps", counts.gaps),
        ] {
            dict.set_item(key, value)?;
        }
        Ok(dict)
    }

    /// States taken so far.
    #[getter]
    fn processed(&mut self) -> PyResult<u64> {
        let links = self.links()?;
        Ok(on_link!(links, l => l.processed()))
    }

    /// Runs each hand-over — from `answer` until `next_state` has the next state — on `core`
    /// (the run's loop core, where handing over to the simulator is a context switch; across
    /// the cores of a virtual machine a wake-up costs tens of µs). Between them the thread has
    /// its own cores back. None stops it.
    #[pyo3(signature = (core))]
    pub(crate) fn pin_hand_overs(&mut self, core: Option<usize>) {
        self.pinned = core.and_then(|core| own_cores().map(|own| (core, own)));
    }

    /// Drops the ports and the node now (Python would leave it to the collector).
    pub(crate) fn close(&mut self) {
        self.links = None;
    }
}
