//! `Environment`: the Gymnasium environment's step in Rust — the action to joint targets, the
//! command, the recorder's metrics and the reward, the wait for the next state, and the
//! observation and the ground truth's numbers written where Python has numpy views of them.
//! Python keeps only what Gymnasium needs of it: the dictionaries and the run's processes.
//! A step built in Python cost about 25 µs beside the loop's 130 µs cycle; here it is a few.

use crate::link::Link;
use ::inhand_controller::ReferencePose;
use ::inhand_controller::frames::{
    COMMAND_FLAG_HELD, FINGERS, GroundTruth, JOINTS, Phase, Pose, STATE_FLAG_POSE_INVALID, SimState,
    state_flag_tip_invalid,
};
use inhand_metrics::{EpisodeMetrics, SUCCESS_ERROR_RATIO};
use pyo3::buffer::PyBuffer;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// The observation's numbers, as Python's views read them (docs/python.md's keys).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct Observation {
    pub joint_angles_rad: [f64; JOINTS],
    pub tip_locations_palm_m: [[f64; 3]; FINGERS],
    pub tip_forces_n: [f64; FINGERS],
    pub object_pose_palm: [f64; 7],
    pub reference_pose_palm: [f64; 7],
    pub time_s: f64,
    pub tip_in_contact: [i8; FINGERS],
    pub tip_valid: [i8; FINGERS],
    pub pose_valid: i8,
}

/// The ground truth's numbers `info` carries.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct TruthNumbers {
    pub object_pose_world: [f64; 7],
    pub object_velocity_m_s: [f64; 3],
    pub object_angular_velocity_rad_s: [f64; 3],
    pub true_contacts: [u8; FINGERS],
    pub finger_collisions: u32,
}

/// The reward's weights (docs/python.md).
#[derive(Debug, Clone, Copy, FromPyObject)]
pub struct Weights {
    #[pyo3(item)]
    tracking: f64,
    #[pyo3(item)]
    lost_contact: f64,
    #[pyo3(item)]
    collision: f64,
    #[pyo3(item)]
    failure: f64,
}

/// One episode of the environment: the controller's link to its run (with the ground truth),
/// the recorder's metrics and the controller's reference pose.
#[pyclass(module = "inhand_controller", unsendable)]
pub struct Environment {
    link: Link,
    metrics: EpisodeMetrics,
    reference: ReferencePose,
    limits: [(f64, f64); JOINTS],
    weights: Weights,
    sparse_reward: bool,
    observation: Box<Observation>,
    truth: Box<TruthNumbers>,
    last_targets: Option<[f64; JOINTS]>,
    non_finite_actions: u64,
    state_check: Option<String>,
    ended: bool,
    /// Time spent waiting for states so far (a benchmark's breakdown of a step).
    waited: std::time::Duration,
}

/// An action's 17 values from a buffer of 4- or 8-byte floats, or a sequence of numbers;
/// None for anything else (the caller names what it is).
fn action_values(action: &Bound<'_, PyAny>) -> Option<[f64; JOINTS]> {
    let py = action.py();
    let mut values = [0.0; JOINTS];
    if let Ok(buffer) = PyBuffer::<f32>::get(action) {
        let mut single = [0.0f32; JOINTS];
        buffer.copy_to_slice(py, &mut single).ok()?;
        return Some(single.map(f64::from));
    }
    if let Ok(buffer) = PyBuffer::<f64>::get(action) {
        buffer.copy_to_slice(py, &mut values).ok()?;
        return Some(values);
    }
    let list: Vec<f64> = action.extract().ok()?;
    (list.len() == JOINTS).then(|| {
        values.copy_from_slice(&list);
        values
    })
}

fn pose_numbers(pose: &Pose) -> [f64; 7] {
    let (p, q) = (pose.position_m, pose.orientation_xyzw);
    [p[0], p[1], p[2], q[0], q[1], q[2], q[3]]
}

impl Environment {
    fn state(&self) -> &SimState {
        self.link.state()
    }

    /// Takes the next state and writes the observation and the truth's numbers.
    fn receive(&mut self, py: Python<'_>, started: Option<Bound<'_, PyAny>>) -> PyResult<()> {
        let waiting = std::time::Instant::now();
        self.state_check = self.link.next_state(py, started)?;
        self.waited += waiting.elapsed();
        let state = *self.state();
        let o = &mut *self.observation;
        o.joint_angles_rad = state.joint_angles_rad;
        let flags = state.header.flags;
        for (i, tip) in state.fingertips.iter().enumerate() {
            o.tip_locations_palm_m[i] = tip.location_palm_m;
            o.tip_forces_n[i] = tip.force_n;
            o.tip_in_contact[i] = i8::from(tip.in_contact != 0);
            o.tip_valid[i] = i8::from(flags & state_flag_tip_invalid(i) == 0);
        }
        o.object_pose_palm = pose_numbers(&state.object_pose_palm);
        o.pose_valid = i8::from(flags & STATE_FLAG_POSE_INVALID == 0);
        // The controller's reference for this state: the pose itself while grasping, at the
        // end, and for a phase number that is none (a corrupt frame's).
        let reference = Phase::from_raw(state.header.phase)
            .and_then(|phase| self.reference.at(phase, state.header.sim_time_ns, &state.object_pose_palm.to_isometry()))
            .map_or(state.object_pose_palm, |r| Pose::from_isometry(&r));
        o.reference_pose_palm = pose_numbers(&reference);
        o.time_s = state.header.sim_time_ns as f64 * 1e-9;
        if let Some(truth) = self.link.truth() {
            let t = &mut *self.truth;
            t.object_pose_world = pose_numbers(&truth.object_pose_world);
            t.object_velocity_m_s = truth.object_linear_velocity_m_s;
            t.object_angular_velocity_rad_s = truth.object_angular_velocity_rad_s;
            t.true_contacts = truth.contacts.map(|c| u8::from(c.in_contact != 0));
            t.finger_collisions = truth.finger_collisions;
        }
        Ok(())
    }

    /// Sends `targets` with `flags`, the reference of the state they answer, no planned force.
    fn send(&mut self, py: Python<'_>, targets: [f64; JOINTS], flags: u32) -> PyResult<()> {
        let reference = self.observation.reference_pose_palm;
        let command = self.link.command_mut();
        command.target_joint_angles_rad = targets;
        command.reference_pose_palm = Pose {
            position_m: [reference[0], reference[1], reference[2]],
            orientation_xyzw: [reference[3], reference[4], reference[5], reference[6]],
        };
        command.planned_force_n = [0.0; FINGERS];
        self.link.answer(py, flags)?;
        self.last_targets = Some(targets);
        Ok(())
    }

    /// Adds this cycle's truth to the metrics, with the command that answered its state; the
    /// reward the cycle earns (docs/python.md).
    fn judge(&mut self) -> f64 {
        let Some(truth) = self.link.truth().copied() else { return 0.0 };
        self.metrics.add(&truth, self.link.command());
        if !matches!(truth.header.phase(), Some(Phase::Stabilise | Phase::Manipulate)) || self.sparse_reward {
            return 0.0;
        }
        reward_of(&truth, &self.weights, self.metrics.tracking_error_ratio())
    }

    /// The targets that hold the joints: the last sent; before the first, as the Rust guard holds.
    fn hold(&self) -> [f64; JOINTS] {
        self.last_targets.unwrap_or_else(|| ::inhand_controller::first_hold(self.state(), &self.limits))
    }

    fn done(&self) -> bool {
        self.state().header.phase() == Some(Phase::Done)
    }
}

/// A cycle's dense reward: at most 1 for holding on, less the lost contacts, a finger
/// collision and, while manipulating, the tracking error over the success bound (at most 1).
fn reward_of(truth: &GroundTruth, w: &Weights, error: Option<f64>) -> f64 {
    let off = truth.contacts.iter().filter(|c| c.in_contact == 0).count() as f64;
    let mut reward =
        1.0 - w.lost_contact * off / FINGERS as f64 - w.collision * f64::from(u8::from(truth.finger_collisions > 0));
    if truth.header.phase() == Some(Phase::Manipulate)
        && let Some(error) = error
    {
        reward -= w.tracking * (error / SUCCESS_ERROR_RATIO).min(1.0);
    }
    reward
}

#[pymethods]
impl Environment {
    /// Joins run `run_id` on engine `sim` as its controller, with the ground truth. `task`
    /// and `config` (JSON) as `Controller` takes them; `limits` the joints' (low, high), rad;
    /// `weights` the reward's (tracking, lost_contact, collision, failure).
    #[new]
    #[pyo3(signature = (run_id, sim, peer_timeout_s, startup_timeout_s, task, config, limits, weights, sparse_reward))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        run_id: &str,
        sim: &str,
        peer_timeout_s: f64,
        startup_timeout_s: f64,
        task: &str,
        config: &str,
        limits: Vec<(f64, f64)>,
        weights: Weights,
        sparse_reward: bool,
    ) -> PyResult<Self> {
        let (task, config) = crate::episode_of(task, Some(config), "inhand")?;
        let limits: [(f64, f64); JOINTS] = limits
            .try_into()
            .map_err(|l: Vec<_>| PyValueError::new_err(format!("{} joint limits given, {JOINTS} wanted", l.len())))?;
        let link = Link::new(py, run_id, sim, peer_timeout_s, startup_timeout_s, true, None)?;
        Ok(Self {
            link,
            metrics: EpisodeMetrics::new(task, &config.timing),
            reference: ReferencePose::new(task, config.timing.clone()),
            limits,
            weights,
            sparse_reward,
            observation: Box::new(crate::link::zeroed()),
            truth: Box::new(crate::link::zeroed()),
            last_targets: None,
            non_finite_actions: 0,
            state_check: None,
            ended: false,
            waited: std::time::Duration::ZERO,
        })
    }

    /// Waits for the episode's first state. `started`, a callable, says whether the run's
    /// launcher is still going (asked every 200 ms meanwhile).
    #[pyo3(signature = (started = None))]
    fn first(&mut self, py: Python<'_>, started: Option<Bound<'_, PyAny>>) -> PyResult<()> {
        self.receive(py, started)
    }

    /// One control cycle: `action` (17 values in [-1, 1], clipped; -1 a joint's lower limit,
    /// 1 its upper) answers the last state, then the next state is awaited. Returns (reward,
    /// terminated, truncated); at the last state the rejection counts go to the recorder.
    /// Raises ValueError for an action that is not 17 numbers; a non-finite one goes on (the
    /// simulator's command filter holds the joints) and is counted.
    fn step(&mut self, py: Python<'_>, action: &Bound<'_, PyAny>) -> PyResult<(f64, bool, bool)> {
        if self.ended {
            return Err(PyValueError::new_err("the episode has ended"));
        }
        let action = action_values(action).ok_or_else(|| PyValueError::new_err("not 17 numbers"))?;
        if action.iter().any(|a| !a.is_finite()) {
            self.non_finite_actions += 1;
        }
        let targets = std::array::from_fn(|k| {
            let (lo, hi) = self.limits[k];
            0.5 * (lo + hi) + 0.5 * (hi - lo) * action[k].clamp(-1.0, 1.0)
        });
        self.send(py, targets, 0)?;
        let mut reward = self.judge();
        self.receive(py, None)?;
        let terminated = self.metrics.failure().is_some();
        let done = self.done();
        if terminated && !self.sparse_reward {
            reward -= self.weights.failure;
        }
        if done {
            if self.sparse_reward && !terminated {
                reward = f64::from(u8::from(self.metrics.outcome().success));
            }
            self.link.finish(py)?;
            self.ended = true;
        }
        Ok((reward, terminated, done && !terminated))
    }

    /// Ends an episode before its last state: held targets answer every state to the last
    /// (every process then ends as in any run), and the rejection counts go to the recorder.
    fn hold_to_end(&mut self, py: Python<'_>) -> PyResult<()> {
        while !self.ended {
            if self.done() {
                self.link.finish(py)?;
                self.ended = true;
            } else {
                self.send(py, self.hold(), COMMAND_FLAG_HELD)?;
                self.receive(py, None)?;
            }
        }
        Ok(())
    }

    /// Where the observation's numbers are (an `Observation`, `#[repr(C)]`).
    #[getter]
    fn observation_address(&self) -> usize {
        std::ptr::from_ref::<Observation>(&self.observation) as usize
    }

    /// Where the truth's numbers are (a `TruthNumbers`, `#[repr(C)]`).
    #[getter]
    fn truth_address(&self) -> usize {
        std::ptr::from_ref::<TruthNumbers>(&self.truth) as usize
    }

    /// Whether the last state came with its ground truth.
    #[getter]
    fn has_truth(&self) -> bool {
        self.link.truth().is_some()
    }

    /// The last state's phase, numbered as the observation's (grasp 0 … done 3; 0 for none).
    #[getter]
    fn phase_index(&self) -> u32 {
        Phase::from_raw(self.state().header.phase).map_or(0, |p| p as u32 - Phase::Grasp as u32)
    }

    #[getter]
    fn seq(&self) -> u64 {
        self.state().header.seq
    }

    /// Whether the episode's last state has been answered (the counts sent).
    #[getter]
    fn ended(&self) -> bool {
        self.ended
    }

    /// What the frame checks found in the last state, or None.
    #[getter]
    fn state_check(&self) -> Option<String> {
        self.state_check.clone()
    }

    /// Seconds spent waiting for states (the simulator's and the noise injector's share of
    /// the steps), so far this episode.
    #[getter]
    fn waited_s(&self) -> f64 {
        self.waited.as_secs_f64()
    }

    /// The last truth's finger collisions (bit `i * 4 + j` when finger `i` touches finger `j`).
    #[getter]
    fn finger_collisions(&self) -> u32 {
        self.truth.finger_collisions
    }

    #[getter]
    fn non_finite_actions(&self) -> u64 {
        self.non_finite_actions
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

    /// The last state's frame, as bytes (`Controller.step` takes it).
    fn state_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, pyo3::types::PyBytes> {
        self.link.state_bytes(py)
    }

    /// Its ground truth's frame, as bytes, or None.
    fn truth_bytes<'py>(&self, py: Python<'py>) -> Option<Bound<'py, pyo3::types::PyBytes>> {
        self.link.truth_bytes(py)
    }

    /// The last command sent, as bytes.
    fn command_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, pyo3::types::PyBytes> {
        self.link.command_bytes(py)
    }

    /// As `Link.pin_hand_overs`.
    #[pyo3(signature = (core))]
    fn pin_hand_overs(&mut self, core: Option<usize>) {
        self.link.pin_hand_overs(core);
    }

    /// Drops the ports and the node now.
    fn close(&mut self) {
        self.link.close();
    }
}
