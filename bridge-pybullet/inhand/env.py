"""The Gymnasium environment `inhand/InHand-v0`: one inhand run per episode, with this
process in the controller's place.

`reset(seed)` starts `inhand run --controller external` (the simulator, the noise injector and
the recorder as processes) and joins the run as its controller; `step(action)` answers the
sensed state with joint targets and waits for the next one: one lockstep control cycle. See
docs/python.md for the spaces, their units, the reward and the ending."""

import atexit
import copy
import ctypes
import itertools
import json
import os
import pathlib
import shutil
import signal
import subprocess
import tempfile

import gymnasium
import numpy as np
from gymnasium import spaces

from bridge_pybullet import __main__ as bridge_cli
from bridge_pybullet import frames

from inhand_controller import SUCCESS_ERROR_RATIO

from .episode import Episode, brief_of, reference_of
from .options import RunOptions
from .lockstep import ControllerLink, hold, joint_targets_problem, wait_for_exit

# Phase numbers of the observation: grasp 0, stabilise 1, manipulate 2, done 3.
PHASE_INDEX = {frames.PHASE_GRASP: 0, frames.PHASE_STABILISE: 1, frames.PHASE_MANIPULATE: 2, frames.PHASE_DONE: 3}
SIM_STATE_DTYPE = np.dtype(frames.SimState)
GROUND_TRUTH_DTYPE = np.dtype(frames.GroundTruth)


def _doubles(field, count):
    """The slice of a sensed state's field among its 8-byte words."""
    start = SIM_STATE_DTYPE.fields[field][1] // 8
    return slice(start, start + count)


JOINTS = _doubles("joint_angles_rad", frames.JOINTS)
TIP_DOUBLES = ctypes.sizeof(frames.FingertipContact) // 8
TIPS = _doubles("fingertips", frames.FINGERS * TIP_DOUBLES)
POSE = _doubles("object_pose_palm", 7)
# Each fingertip's contact flag among the frame's 4-byte words.
IN_CONTACT = np.array([(SIM_STATE_DTYPE.fields["fingertips"][1] + i * ctypes.sizeof(frames.FingertipContact)
                        + frames.FingertipContact.in_contact.offset) // 4 for i in range(frames.FINGERS)])
# Each fingertip's invalid bit in a sensed state's flags.
TIP_FLAGS = np.array([frames.state_flag_tip_invalid(i) for i in range(frames.FINGERS)])
# The reward's weights (docs/python.md; `make(..., reward_weights={...})` changes them): per
# cycle held at most 1, less `tracking` × the tracking error over the success bound (at most
# 1), less `lost_contact` for all four fingertips off the object and `collision` for
# colliding fingers; `failure` once for a failure. Holding on is worth more than failing early.
REWARD_WEIGHTS = {"tracking": 1.0, "lost_contact": 0.25, "collision": 0.25, "failure": 10.0}
# The observation's bounds where the physics bounds it: the joints within their limits and
# this margin (a servo pushed by the object overshoots a little), fingertips within the hand's
# reach of the palm, forces within what the servos can press, a pose's position within this
# distance of the palm (a dropped object falls until the episode's end) and its quaternion
# within the unit cube.
JOINT_MARGIN_RAD = 0.1
REACH_M = 0.5
FORCE_MAX_N = 100.0
POSITION_MAX_M = 20.0
# `make(..., object=RANDOM_OBJECT)`: an object drawn at every reset.
RANDOM_OBJECT = "random"
# `make(..., randomize={...})`: what each reset draws from its seed. Ranges (LOW, HIGH) of the
# drawn object's mass (kg, log-uniform), friction and thickness across the grasp (m), which need
# `object="random"`; ranges of the white noise (m, N), uniform; lists to choose the gravity
# direction and the sensor preset from, equally likely.
OBJECT_RANGES = ("mass_kg", "friction", "thickness_m")
NOISE_RANGES = ("pos_noise", "force_noise")
CHOICES = ("gravity", "sensor")
_runs = itertools.count()


class InHandEnv(gymnasium.Env):
    """inhand's in-hand manipulation as a Gymnasium environment (see the module's doc)."""

    # AsyncVectorEnv and SyncVectorEnv reset an environment on the step after its episode ended.
    # `render_mode="rgb_array"`: `render()` draws the hand and the object from the ground truth
    # (one frame per step, 1 ms of simulated time: `render_fps`).
    metadata = {"render_modes": ["rgb_array"], "render_fps": 1000,
                "autoreset_mode": gymnasium.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, object=None, motion=None, sensor=None, gravity=None, sim=None, preset=None, pos_noise=None,
                 force_noise=None, config=None, reference=None, out=None, inhand=None, peer_timeout_ms=600_000,
                 startup_timeout_ms=20000, pin=True, reward_weights=None, sparse_reward=False, render_mode=None,
                 render_size=(480, 360), randomize=None):
        self.inhand = bridge_cli.find_inhand(inhand)
        self.contract = bridge_cli.inhand_json(self.inhand, ["contract", "--json"])
        # Every option a run of the launcher takes; None is the command line's default.
        # `object="random"`: each reset draws its object from `inhand bench objects`'
        # distribution with the reset's seed (the brief, object-blind, is the default object's).
        self.random_object = object == RANDOM_OBJECT
        self.randomize = _checked_randomize(randomize, self.random_object)
        if self.random_object:
            object = None
        self.options = RunOptions(self.contract, object=object, motion=motion, sensor=sensor, gravity=gravity,
                                  sim=sim, preset=preset, pos_noise=pos_noise, force_noise=force_noise,
                                  config=config, reference=reference, peer_timeout_ms=peer_timeout_ms,
                                  startup_timeout_ms=startup_timeout_ms,
                                  controller=self.contract["external_controller"])
        self.peer_timeout_ms, self.startup_timeout_ms = peer_timeout_ms, startup_timeout_ms
        # What the episode is, checked before any process starts (a bad object or motion here).
        self.brief = brief_of(self.inhand, self.options)
        for key in CHOICES:  # each choice checked now, not at the reset that draws it
            for value in self.randomize.get(key, []):
                brief_of(self.inhand, _with(self.options, key, value))
        self.episode = Episode.from_brief(self.brief, run_id="", seed=1)
        self._temporary = out is None
        self._out_text = str(out) if out is not None else None
        self.out = pathlib.Path(out) if out is not None else pathlib.Path(tempfile.mkdtemp(prefix="inhand-gym-"))
        limits = self.episode.joint_limits_rad
        self.low, self.high = limits[:, 0], limits[:, 1]
        self._middle, self._half_range = 0.5 * (self.low + self.high), 0.5 * (self.high - self.low)
        unknown = set(reward_weights or {}) - set(REWARD_WEIGHTS)
        if unknown:
            raise ValueError(f"inhand/InHand-v0: reward_weights {sorted(unknown)}: the weights are {sorted(REWARD_WEIGHTS)}")
        self.reward_weights = {**REWARD_WEIGHTS, **(reward_weights or {})}
        self.sparse_reward = sparse_reward
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"inhand/InHand-v0: render_mode {render_mode!r}: the modes are "
                             f"{self.metadata['render_modes']} (or None)")
        self.render_mode = render_mode
        self.render_size = tuple(render_size)
        self._painter = None
        self._command_bytes = None
        self.action_space = spaces.Box(-1.0, 1.0, (frames.JOINTS,), np.float32)
        fingers = frames.FINGERS
        pose_bound = np.array([POSITION_MAX_M] * 3 + [1.0] * 4)
        pose = spaces.Box(low=-pose_bound, high=pose_bound, dtype=np.float64)
        self.observation_space = spaces.Dict({
            "joint_angles_rad": spaces.Box(low=self.low - JOINT_MARGIN_RAD, high=self.high + JOINT_MARGIN_RAD,
                                           dtype=np.float64),
            "tip_locations_palm_m": spaces.Box(-REACH_M, REACH_M, shape=(fingers, 3), dtype=np.float64),
            "tip_forces_n": spaces.Box(0.0, FORCE_MAX_N, shape=(fingers,), dtype=np.float64),
            "tip_in_contact": spaces.MultiBinary(fingers),
            "tip_valid": spaces.MultiBinary(fingers),
            "object_pose_palm": pose,
            "pose_valid": spaces.MultiBinary(1),
            "reference_pose_palm": pose,
            "phase": spaces.Discrete(len(PHASE_INDEX)),
            "time_s": spaces.Box(low=0.0, high=self.brief["episode_s"] + 1.0, shape=(1,), dtype=np.float64),
        })
        # Whether each step's hand-over runs on the run's loop core (see `reset`).
        self.pin = pin
        self._launcher = None
        self._link = None
        self._log = None
        self._state = None
        self._truth_bytes = None
        # An environment never closed still ends its run when the interpreter exits (else the
        # run's processes would wait for it for the peer timeout).
        atexit.register(self.close)

    # -- the episode's run -------------------------------------------------------------------

    def _start(self, seed):
        from inhand_controller import Judge

        run_id = f"gym{os.getpid()}x{next(_runs)}"
        self.options.seed, self.options.run_id, self.options.out = seed, run_id, self.out
        self.episode = Episode.from_brief(self.brief, run_id=run_id, seed=seed)
        self.out.mkdir(parents=True, exist_ok=True)
        # What this reset draws (the noise, gravity, sensor), from its seed: the same seed, the
        # same episode. The object's draw has its own generator, seeded alike.
        chance = np.random.default_rng(seed)
        for key in NOISE_RANGES:
            if key in self.randomize:
                setattr(self.options, key, float(chance.uniform(*self.randomize[key])))
        for key in CHOICES:
            if key in self.randomize:
                setattr(self.options, key, str(self.randomize[key][chance.integers(len(self.randomize[key]))]))
        if self.random_object:
            ranges = [f"--{key.replace('_', '-')}={lo},{hi}" for key, (lo, hi) in self.randomize.items()
                      if key in OBJECT_RANGES]
            drawn = bridge_cli.inhand_json(self.inhand, ["draw-object", f"--seed={seed}", *ranges])
            path = self.out / "object.toml"
            path.write_text(drawn["toml"])
            self.options.object = str(path)
            self._object = {key: drawn["draw"][key] for key in ("shape", "dimensions_m", "mass_kg", "friction")}
        else:
            self._object = self.options.object
        self._drawn = {key: getattr(self.options, key) for key in (*NOISE_RANGES, *CHOICES)
                       if key in self.randomize}
        if any(key in self.randomize for key in CHOICES):
            # Gravity and the sensor are in what a controller may know: the episode's own.
            self.brief = brief_of(self.inhand, self.options)
            self.episode = Episode.from_brief(self.brief, run_id=run_id, seed=seed)
        self._out_text = str(self.out)
        argv = [self.inhand, "run", *self.options.argv()]
        self._log = open(self.out / "launcher.log", "w")
        # A session of its own: the run can be ended as one group, and a terminal's Ctrl-C
        # reaches this process only.
        self._launcher = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=self._log, stderr=self._log,
                                          start_new_session=True)
        self._link = ControllerLink(run_id, self.options.sim, self.peer_timeout_ms / 1000,
                                    self.startup_timeout_ms / 1000, truth=True)
        self._judge = Judge(self.episode.task, self.episode.config_json)
        self._reference = reference_of(self.episode)
        self._last_targets = None
        self._command_bytes = None
        self._painter = None
        self._done = False
        self._non_finite_actions = 0

    def _receive(self):
        """The next sensed state and its ground truth, copied out of the link."""
        try:
            self._state_check = self._link.next_state(started=lambda: self._launcher.poll() is None)
        except Exception as e:
            self._abort()
            raise RuntimeError(f"inhand/InHand-v0: {e}{self._launcher_words()}") from e
        link = self._link.link
        self._sensed_bytes = link.state_bytes()
        self._state = frames.SimState.from_buffer_copy(self._sensed_bytes)
        self._truth_bytes = link.truth_bytes()
        self._truth = None if self._truth_bytes is None else frames.GroundTruth.from_buffer_copy(self._truth_bytes)
        return self._state

    def _observation(self, state):
        # The frame's bytes seen as 8-byte floats and 4-byte words: plain slices, no per-field
        # lookups (the frame is `#[repr(C)]` with 8-byte alignment throughout). One copy, so
        # that the observation's arrays are writable views of the caller's own.
        f = np.frombuffer(self._sensed_bytes, dtype=np.float64).copy()
        words = f.view(np.uint32)
        header = state.header
        flags = header.flags
        tips = f[TIPS].reshape(frames.FINGERS, TIP_DOUBLES)
        object_pose = f[POSE]
        self._reference_pose = self._reference.at(header.phase, header.sim_time_ns, object_pose.tolist())
        return {
            "joint_angles_rad": f[JOINTS],
            "tip_locations_palm_m": tips[:, :3],
            "tip_forces_n": tips[:, 3],
            "tip_in_contact": (words[IN_CONTACT] != 0).astype(np.int8),
            "tip_valid": ((flags & TIP_FLAGS) == 0).astype(np.int8),
            "object_pose_palm": object_pose,
            "pose_valid": np.array([not flags & frames.STATE_FLAG_POSE_INVALID], dtype=np.int8),
            "reference_pose_palm": np.array(self._reference_pose),
            "phase": PHASE_INDEX.get(header.phase, 0),
            "time_s": np.array([header.sim_time_ns * 1e-9]),
        }

    def _info(self):
        # A drawn object is the caller's to keep: a copy each time.
        drawn = self._object if isinstance(self._object, str) else copy.deepcopy(self._object)
        info = {"seq": self._state.header.seq, "failure": self._judge.failure, "object": drawn,
                "drawn": dict(self._drawn),
                "non_finite_actions": self._non_finite_actions,
                "state_check": self._state_check,
                "tracking_error_ratio": self._judge.tracking_error_ratio, "run_dir": self._out_text}
        if self._truth is not None:
            truth = np.frombuffer(self._truth_bytes, dtype=GROUND_TRUTH_DTYPE)[0]
            pose = truth["object_pose_world"]
            info.update({
                "object_pose_world": np.concatenate([pose["position_m"], pose["orientation_xyzw"]]),
                "object_velocity_m_s": truth["object_linear_velocity_m_s"].copy(),
                "object_angular_velocity_rad_s": truth["object_angular_velocity_rad_s"].copy(),
                "true_contacts": truth["contacts"]["in_contact"] != 0,
                "finger_collisions": int(truth["finger_collisions"]),
            })
        return info

    def _judge_truth(self, command_bytes):
        """Adds this cycle's truth to the metrics; the reward it earns."""
        truth = self._truth
        if truth is None:
            return 0.0
        self._judge.add(self._truth_bytes, command_bytes)
        phase = truth.header.phase
        if phase not in (frames.PHASE_STABILISE, frames.PHASE_MANIPULATE):
            return 0.0
        if self.sparse_reward:
            return 0.0
        w = self.reward_weights
        off = sum(1 for c in truth.contacts if not c.in_contact)
        reward = 1.0 - w["lost_contact"] * off / frames.FINGERS - w["collision"] * (truth.finger_collisions > 0)
        error = self._judge.tracking_error_ratio
        if phase == frames.PHASE_MANIPULATE and error is not None:
            reward -= w["tracking"] * min(error / SUCCESS_ERROR_RATIO, 1.0)
        return reward

    def _answer(self, targets, flags=0):
        self._link.answer(targets, flags=flags, reference=self._reference_pose)
        self._last_targets = targets
        return self._link.link.command_bytes()

    def _finish(self):
        """The run's end: the rejection counts to the recorder, then the processes' exit."""
        if self._link is None:
            return
        if not self._done:
            # Answered with held targets to its last state: every process then ends as in any run.
            try:
                while self._state.header.phase != frames.PHASE_DONE:
                    self._answer(hold(self._last_targets, self._state, self.episode.joint_limits_rad),
                                 flags=frames.COMMAND_FLAG_HELD)
                    self._receive()
                self._end_of_episode()
            except RuntimeError:
                return
        self._link.close()
        self._link = None
        if not wait_for_exit(self._launcher, self.peer_timeout_ms / 1000 + 30):
            self._abort()
        self._close_log()

    def _end_of_episode(self):
        """The last state is in: the rejection counts go to the recorder, which then completes
        the log and the summary while the caller goes on."""
        self._link.finish()
        self._done = True

    def _abort(self):
        """Ends the run at once: its processes killed, and what they leave in shared memory
        removed by the launcher's sweep of dead nodes (`inhand run` starts with it)."""
        if self._link is not None:
            self._link.close()
            self._link = None
        if self._launcher is not None and self._launcher.poll() is None:
            try:
                os.killpg(self._launcher.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self._launcher.wait()
        self._close_log()

    def _close_log(self):
        if self._log is not None:
            self._log.close()
            self._log = None

    def _launcher_words(self):
        if self._launcher is None or self._launcher.poll() is None:
            return ""
        text = (self.out / "launcher.log").read_text(errors="replace").strip().splitlines()
        return f" ({text[-1]})" if text else ""

    # -- Gymnasium ---------------------------------------------------------------------------

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._finish()
        episode_seed = seed if seed is not None else int(self.np_random.integers(0, 2**31))
        self._start(episode_seed)
        state = self._receive()
        # Each step's hand-over to the simulator runs on the loop's core, where it is a context
        # switch (across cores of a virtual machine a wake-up costs tens of µs); between steps
        # the caller's thread has its own cores.
        if self.pin:
            self._link.link.pin_hand_overs(self._loop_core())
        observation = self._observation(state)
        # The first cycle's truth is judged with the first command, in `step`.
        return observation, self._info()

    def targets_of(self, action):
        """The joint targets (rad) of a normalised action: -1 each joint's lower limit, 1 its upper."""
        return self._middle + self._half_range * np.clip(action, -1.0, 1.0)

    def action_of(self, targets):
        """The normalised action of joint targets (rad): `targets_of`'s inverse."""
        return np.clip(2.0 * (np.asarray(targets) - self.low) / (self.high - self.low) - 1.0, -1.0, 1.0)

    def _loop_core(self):
        """The core the run's loop runs on (the launcher's `placement.json`), or None."""
        try:
            core = json.loads((self.out / "placement.json").read_text()).get("controller_core")
        except (OSError, ValueError):
            return None
        return core if isinstance(core, int) and core in os.sched_getaffinity(0) else None

    def step(self, action):
        if self._link is None or self._done:
            raise RuntimeError("inhand/InHand-v0: step() after the episode ended: call reset()")
        if not check_action(action):
            self._non_finite_actions += 1
        command = self._answer(self.targets_of(action))
        self._command_bytes = command
        reward = self._judge_truth(command)
        state = self._receive()
        observation = self._observation(state)
        failure = self._judge.failure
        terminated = failure is not None
        truncated = state.header.phase == frames.PHASE_DONE and not terminated
        if terminated and not self.sparse_reward:
            reward -= self.reward_weights["failure"]
        if state.header.phase == frames.PHASE_DONE:
            if self.sparse_reward and not terminated:
                reward = float(self._judge.succeeded)
            self._end_of_episode()
        return observation, reward, terminated, truncated, self._info()

    def render(self):
        """With `render_mode="rgb_array"`, the picture of the last state (height × width × 3
        `uint8`): the hand at its joint angles, the object at its true pose, the true contacts
        (green), the sensed ones with the sensed force (blue) and the planned force (red);
        drawn on the CPU by the Rust module, the same on every engine. Else None."""
        if self.render_mode != "rgb_array" or self._state is None or self._truth_bytes is None:
            return None
        if self._painter is None:
            from inhand_controller import Painter

            width, height = self.render_size
            self._painter = Painter(self.options.object or "cylinder", width, height)
        width, height = self._painter.size
        rgb = self._painter.paint(self._sensed_bytes, self._truth_bytes, self._command_bytes)
        return np.frombuffer(rgb, dtype=np.uint8).reshape(height, width, 3)

    @property
    def sensed_bytes(self):
        """The last sensed state's frame (bytes), as `inhand_controller.Controller.step` takes it."""
        return self._sensed_bytes

    def close(self):
        try:
            self._finish()
        finally:
            self._abort()
            if self._temporary:
                shutil.rmtree(self.out, ignore_errors=True)
            atexit.unregister(self.close)
        super().close()


class ResidualOnInhand(gymnasium.Wrapper):
    """The action is a residual on inhand's controller's targets: `scale_rad × action` (action
    in [-1, 1]) is added to what inhand's controller (the Python module, the same code as its
    process) answers to the sensed state, and the sum clipped into the joint limits. The
    observation gains `inhand_targets_rad`, that answer."""

    def __init__(self, env, scale_rad=0.05, preset="inhand"):
        super().__init__(env)
        self.scale_rad, self.preset = scale_rad, preset
        self.observation_space = spaces.Dict({
            **env.observation_space.spaces,
            "inhand_targets_rad": spaces.Box(low=env.unwrapped.low, high=env.unwrapped.high, dtype=np.float64),
        })

    def _with_base(self, observation):
        base = self.unwrapped
        answer = self._controller.step(base.sensed_bytes)
        if answer is None:
            targets = np.array(self._base_targets)
        else:
            targets = np.array(frames.JointCommand.from_buffer_copy(answer).target_joint_angles_rad)
        self._base_targets = targets
        return {**observation, "inhand_targets_rad": targets}

    def reset(self, *, seed=None, options=None):
        from inhand_controller import Controller

        observation, info = self.env.reset(seed=seed, options=options)
        episode = self.unwrapped.episode
        self._controller = Controller(episode.task, episode.config_json)
        self._base_targets = None
        return self._with_base(observation), info

    def step(self, action):
        check_action(action)
        base = self.unwrapped
        targets = np.clip(self._base_targets + self.scale_rad * np.clip(action, -1.0, 1.0), base.low, base.high)
        observation, reward, terminated, truncated, info = self.env.step(base.action_of(targets))
        return self._with_base(observation), reward, terminated, truncated, info


def _with(options, key, value):
    """A copy of `options` with `key` set to `value`."""
    changed = copy.copy(options)
    setattr(changed, key, value)
    return changed


def _checked_randomize(randomize, random_object):
    """`randomize` as `_start` reads it, or a ValueError naming what is wrong."""
    randomize = dict(randomize or {})
    known = (*OBJECT_RANGES, *NOISE_RANGES, *CHOICES)
    unknown = sorted(set(randomize) - set(known))
    if unknown:
        raise ValueError(f"inhand/InHand-v0: randomize {unknown}: the keys are {list(known)}")
    for key in (*OBJECT_RANGES, *NOISE_RANGES):
        if key in randomize:
            value = randomize[key]
            if not (len(value) == 2 and all(np.isfinite(v) for v in value) and value[0] <= value[1]):
                raise ValueError(f"inhand/InHand-v0: randomize {key}={value!r}: a range (LOW, HIGH), LOW <= HIGH")
            randomize[key] = (float(value[0]), float(value[1]))
    for key in CHOICES:
        if key in randomize:
            value = randomize[key]
            if isinstance(value, str) or len(value) == 0:
                raise ValueError(f"inhand/InHand-v0: randomize {key}={value!r}: a list of values to choose from")
            randomize[key] = [str(v) for v in value]
    if any(key in randomize for key in OBJECT_RANGES) and not random_object:
        raise ValueError(f"inhand/InHand-v0: randomize {[k for k in OBJECT_RANGES if k in randomize]}: "
                         f"an object's ranges need object=\"random\"")
    return randomize


def make_env(**options):
    """`inhand/InHand-v0`'s entry point: the environment, limited to its episode's steps (the
    phases' total for its motion and timing), so that `env.spec.max_episode_steps` says how
    long an episode is. The episode ends at that step anyway (truncated at its last state)."""
    from gymnasium.wrappers import TimeLimit

    env = InHandEnv(**options)
    return TimeLimit(env, max_episode_steps=env.brief["phases"]["total_steps"])


def check_action(action):
    """Refuses an action that is not 17 values, naming what it is (a wrong length would be
    numpy's broadcast error); returns whether all are finite. A non-finite one goes on: the
    simulator's command filter holds the joints and counts it, and `info` counts it too."""
    problem = joint_targets_problem(action, finite=False)
    if problem is not None:
        raise ValueError(f"inhand/InHand-v0: step() got {problem}: an action is {frames.JOINTS} values, shape ({frames.JOINTS},)")
    return bool(np.isfinite(action).all())


def read_summary(run_dir):
    """The recorder's `summary.json` of the environment's last episode (after `reset` or `close`)."""
    return json.loads((pathlib.Path(run_dir) / "summary.json").read_text())
