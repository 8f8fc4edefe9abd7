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

from inhand_controller import OBSERVATION_SIZE, TRUTH_NUMBERS_SIZE

from .episode import Episode, brief_of
from .options import RunOptions
from .lockstep import joint_targets_problem, wait_for_exit

# Phase numbers of the observation: grasp 0, stabilise 1, manipulate 2, done 3.
PHASE_INDEX = {frames.PHASE_GRASP: 0, frames.PHASE_STABILISE: 1, frames.PHASE_MANIPULATE: 2, frames.PHASE_DONE: 3}
# The Rust step's records (`inhand_controller.Environment`'s observation and truth numbers),
# `#[repr(C)]`: their fields as numpy reads them, checked against the module's sizes.
FINGERS, JOINTS = frames.FINGERS, frames.JOINTS
OBSERVATION_DTYPE = np.dtype([
    ("joint_angles_rad", np.float64, JOINTS), ("tip_locations_palm_m", np.float64, (FINGERS, 3)),
    ("tip_forces_n", np.float64, FINGERS), ("object_pose_palm", np.float64, 7),
    ("reference_pose_palm", np.float64, 7), ("time_s", np.float64, 1), ("tip_in_contact", np.int8, FINGERS),
    ("tip_valid", np.int8, FINGERS), ("pose_valid", np.int8, 1)], align=True)
TRUTH_DTYPE = np.dtype([
    ("object_pose_world", np.float64, 7), ("object_velocity_m_s", np.float64, 3),
    ("object_angular_velocity_rad_s", np.float64, 3), ("true_contacts", np.bool_, FINGERS),
    ("finger_collisions", np.uint32)], align=True)
assert OBSERVATION_DTYPE.itemsize == OBSERVATION_SIZE and TRUTH_DTYPE.itemsize == TRUTH_NUMBERS_SIZE


def _array_at(address, dtype, offset, count):
    """`count` elements of `dtype` at `address + offset` (the Rust module's memory), viewed."""
    dtype = np.dtype(dtype)
    memory = (ctypes.c_char * (dtype.itemsize * count)).from_address(address + offset)
    return np.frombuffer(memory, dtype=dtype)


def _plan(record, base):
    """How a record's fields of element type `base` are read out of one copy of them all: the
    start of that run of fields, their count, and each field as (name, slice, shape). Plain
    slices: a structured field's lookup costs microseconds a step."""
    fields = [(name, record.fields[name]) for name in record.names if record.fields[name][0].base == base]
    start = fields[0][1][1]
    plan, count = [], 0
    for name, (kind, offset) in fields:
        first = (offset - start) // base.itemsize
        count = first + int(np.prod(kind.shape, dtype=int))
        plan.append((name, slice(first, count), kind.shape))
    return start, count, plan


def _read(plan, copied):
    """The fields of `plan`, as arrays viewing `copied` (the caller's own copy)."""
    return {name: copied[part] if len(shape) < 2 else copied[part].reshape(shape) for name, part, shape in plan}


OBSERVATION_NUMBERS = _plan(OBSERVATION_DTYPE, np.dtype(np.float64))
OBSERVATION_FLAGS = _plan(OBSERVATION_DTYPE, np.dtype(np.int8))
TRUTH_NUMBERS = _plan(TRUTH_DTYPE, np.dtype(np.float64))
TRUTH_FLAGS = _plan(TRUTH_DTYPE, np.dtype(np.bool_))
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
        self._stepped = False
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
        # An environment never closed still ends its run when the interpreter exits (else the
        # run's processes would wait for it for the peer timeout).
        atexit.register(self.close)

    # -- the episode's run -------------------------------------------------------------------

    def _start(self, seed):
        from inhand_controller import Environment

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
        self._link = Environment(run_id, self.options.sim, self.peer_timeout_ms / 1000, self.startup_timeout_ms / 1000,
                                 self.episode.task, self.episode.config_json,
                                 [tuple(limit) for limit in self.episode.joint_limits_rad.tolist()],
                                 self.reward_weights, self.sparse_reward)
        # numpy's views of the Rust step's records, copied once per step.
        self._views = [(_array_at(address, base, start, count), plan)
                       for address, base, (start, count, plan) in (
                           (self._link.observation_address, np.float64, OBSERVATION_NUMBERS),
                           (self._link.observation_address, np.int8, OBSERVATION_FLAGS),
                           (self._link.truth_address, np.float64, TRUTH_NUMBERS),
                           (self._link.truth_address, np.bool_, TRUTH_FLAGS))]
        self._painter = None
        self._stepped = False

    def _started(self):
        return self._launcher.poll() is None

    def _failed(self, e):
        """The run's link failed: the run ended, and the error with the launcher's last words."""
        self._abort()
        return RuntimeError(f"inhand/InHand-v0: {e}{self._launcher_words()}")

    def _cycle(self, action):
        """One control cycle in Rust: (reward, terminated, truncated)."""
        try:
            try:
                return self._link.step(action)
            except ValueError:  # not 17 numbers as Rust reads them: named, or converted
                check_action(action)
                return self._link.step(np.asarray(action, dtype=np.float64).reshape(-1))
        except ValueError:
            raise
        except Exception as e:
            raise self._failed(e) from e

    def _observation(self):
        (numbers, numbers_plan), (flags, flags_plan) = self._views[:2]
        observation = _read(numbers_plan, numbers.copy())
        observation.update(_read(flags_plan, flags.copy()))
        observation["phase"] = self._link.phase_index
        return observation

    def _info(self):
        link = self._link
        # A drawn object is the caller's to keep: a copy each time.
        drawn = self._object if isinstance(self._object, str) else copy.deepcopy(self._object)
        info = {"seq": link.seq, "failure": link.failure, "object": drawn, "drawn": dict(self._drawn),
                "non_finite_actions": link.non_finite_actions, "state_check": link.state_check,
                "tracking_error_ratio": link.tracking_error_ratio, "run_dir": self._out_text}
        if link.has_truth:
            (numbers, numbers_plan), (flags, flags_plan) = self._views[2:]
            info.update(_read(numbers_plan, numbers.copy()))
            info.update(_read(flags_plan, flags.copy()))
            info["finger_collisions"] = link.finger_collisions
        return info

    def _finish(self):
        """The run's end: the rejection counts to the recorder, then the processes' exit."""
        if self._link is None:
            return
        # Answered with held targets to its last state: every process then ends as in any run.
        try:
            self._link.hold_to_end()
        except Exception:
            self._abort()
            return
        self._link.close()
        self._link = None
        if not wait_for_exit(self._launcher, self.peer_timeout_ms / 1000 + 30):
            self._abort()
        self._close_log()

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
        try:
            self._link.first(started=self._started)
        except Exception as e:
            raise self._failed(e) from e
        # Each step's hand-over to the simulator runs on the loop's core, where it is a context
        # switch (across cores of a virtual machine a wake-up costs tens of µs); between steps
        # the caller's thread has its own cores.
        if self.pin:
            self._link.pin_hand_overs(self._loop_core())
        # The first cycle's truth is judged with the first command, in `step`.
        return self._observation(), self._info()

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
        if self._link is None or self._link.ended:
            raise RuntimeError("inhand/InHand-v0: step() after the episode ended: call reset()")
        reward, terminated, truncated = self._cycle(action)
        self._stepped = True
        return self._observation(), reward, terminated, truncated, self._info()

    def render(self):
        """With `render_mode="rgb_array"`, the picture of the last state (height × width × 3
        `uint8`): the hand at its joint angles, the object at its true pose, the true contacts
        (green), the sensed ones with the sensed force (blue) and the planned force (red);
        drawn on the CPU by the Rust module, the same on every engine. Else None."""
        if self.render_mode != "rgb_array" or self._link is None or not self._link.has_truth:
            return None
        if self._painter is None:
            from inhand_controller import Painter

            width, height = self.render_size
            self._painter = Painter(self.options.object or "cylinder", width, height)
        width, height = self._painter.size
        link = self._link
        command = link.command_bytes() if self._stepped else None
        rgb = self._painter.paint(link.state_bytes(), link.truth_bytes(), command)
        return np.frombuffer(rgb, dtype=np.uint8).reshape(height, width, 3)

    @property
    def sensed_bytes(self):
        """The last sensed state's frame (bytes), as `inhand_controller.Controller.step` takes it."""
        return self._link.state_bytes()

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
