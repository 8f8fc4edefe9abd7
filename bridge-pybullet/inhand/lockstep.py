"""The controller's side of a run's lockstep: `inhand_controller.Link`, the Rust runtime's
controller link (`shared/roles/src/stage/link.rs`), which keeps the rules — this run's
frames only, each cycle once and in order, the frame checks, a silent or dead peer named, the
rejection counts to the recorder after the last state — and waits on the run's own events.
Here only what Python adds: the state and the command as ctypes frames over the link's memory.

The user's Python controller process speaks through it; the Gymnasium environment through
`inhand_controller.Environment`, which steps the same link in Rust."""

import ctypes
import subprocess

import numpy as np
from inhand_controller import Link, LinkError  # noqa: F401 - LinkError is the link's error for callers

from bridge_pybullet import frames

JOINT_BYTES = ctypes.sizeof(ctypes.c_double) * frames.JOINTS
POSE_BYTES = ctypes.sizeof(frames.Pose)
FORCE_BYTES = ctypes.sizeof(ctypes.c_double) * frames.FINGERS


class ControllerLink:
    """The controller's link to run `run_id` on engine `sim` (its frames' tag, its timeouts;
    `events` the run's wake-ups, by default the engine's). With `truth`, it also reads the
    ground truth (the Gymnasium environment's `info`; never a controller's)."""

    def __init__(self, run_id, sim, peer_timeout_s, startup_timeout_s, truth=False, events=None):
        self.link = Link(run_id, sim, peer_timeout_s, startup_timeout_s, truth=truth, events=events)
        # Views of the link's memory: the last state taken, the command to send.
        self.state = frames.SimState.from_address(self.link.state_address)
        self.command = frames.JointCommand.from_address(self.link.command_address)
        # Where `answer` writes: the command's fields, the state's pose.
        self._targets = ctypes.addressof(self.command.target_joint_angles_rad)
        self._reference = ctypes.addressof(self.command.reference_pose_palm)
        self._planned = ctypes.addressof(self.command.planned_force_n)
        self._state_pose = ctypes.addressof(self.state.object_pose_palm)

    def next_state(self, started=None):
        """Waits for this run's next sensed state (then in `state`); returns what the frame
        checks found in it (counted as rejected), or None. `started`, while the first state
        is awaited, says whether the run's launcher is still going (the environment's)."""
        return self.link.next_state(started)

    @property
    def done(self):
        """Whether the last state is the episode's last: answer it with `finish`."""
        return self.link.done

    @property
    def processed(self):
        return self.link.processed

    def answer(self, targets, flags=0, reference=None, planned_force_n=None):
        """Sends the command answering the last state: `targets` (17 joint angles, rad), and
        the reference pose (seven numbers: position, quaternion x, y, z, w) and planned forces
        it carries for the log."""
        # Whole fields written as memory: a ctypes element at a time costs microseconds a step.
        targets = np.ascontiguousarray(targets, dtype=np.float64)
        ctypes.memmove(self._targets, targets.ctypes.data, JOINT_BYTES)
        if reference is None:
            ctypes.memmove(self._reference, self._state_pose, POSE_BYTES)
        else:
            reference = np.ascontiguousarray(reference, dtype=np.float64)
            ctypes.memmove(self._reference, reference.ctypes.data, POSE_BYTES)
        if planned_force_n is None:
            ctypes.memset(self._planned, 0, FORCE_BYTES)
        else:
            planned = np.ascontiguousarray(planned_force_n, dtype=np.float64)
            ctypes.memmove(self._planned, planned.ctypes.data, FORCE_BYTES)
        self.link.answer(flags)

    def finish(self):
        """At the last state: the rejection counts, to the recorder."""
        self.link.finish()

    def close(self):
        self.link.close()


def hold(last_targets, state, limits):
    """The targets that hold the joints for a state that may not be acted on: the last ones;
    before the first, the measured angles where finite (within the limits), else the limit
    nearest zero (as the Rust guard holds)."""
    if last_targets is not None:
        return last_targets
    measured = np.array(state.joint_angles_rad, dtype=float)
    nearest_zero = np.clip(0.0, limits[:, 0], limits[:, 1])
    return np.where(np.isfinite(measured), np.clip(measured, limits[:, 0], limits[:, 1]), nearest_zero)


def wait_for_exit(process, seconds):
    """Waits up to `seconds` for `process` to end; True when it did."""
    try:
        process.wait(timeout=seconds)
    except subprocess.TimeoutExpired:
        return False
    return True


def joint_targets_problem(value, finite=True):
    """What is wrong with `value` as 17 joint targets (`finite`: finite ones), in words (its
    shape or kind, never its repr); None when nothing is."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return f"a {type(value).__name__}"
    if array.size != frames.JOINTS:
        return f"{array.size} value{'s' if array.size != 1 else ''}"
    bad = int(np.count_nonzero(~np.isfinite(array))) if finite else 0
    if bad:
        return f"{bad} non-finite value{'s' if bad != 1 else ''}"
    return None
