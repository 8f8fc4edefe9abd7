"""The controller's side of a run's lockstep, as the Rust stage runtime speaks it
(`shared/runtime/src/stage`): take this run's next sensed state (another run's and repeats
are counted and dropped, skipped cycles counted as gaps), answer it with one command, and at
the last state (phase done) send the rejection counts to the recorder. A silent upstream or a
dead peer ends the wait with an error naming its process.

The user's Python controller process and the Gymnasium environment both speak through it."""

import ctypes
import subprocess

import numpy as np

from bridge_pybullet import frames
from bridge_pybullet.transport import (
    COMMAND, CONTROLLER, CONTROLLER_REJECTIONS, GROUND_TRUTH, SENSED_STATE, SIMULATOR, STREAMS, Node, PeerSilent,
    TransportError,
    consumers, monotonic_ns, process_names, settle, woken_by,
)

JOINT_BYTES = ctypes.sizeof(ctypes.c_double) * frames.JOINTS
STATE_BYTES = ctypes.sizeof(frames.SimState)
POSE_BYTES = ctypes.sizeof(frames.Pose)
# The rejection counts' keys, in the report frame's order (checked against the contract).
OTHER_RUN, REPEATS, NON_FINITE, OUT_OF_RANGE, GAPS = frames.REJECTION_KEYS
# Whom a silent input names.
SENSED_PRODUCER = STREAMS[SENSED_STATE]["producer"]


class ControllerLink:
    """The controller's node and ports in run `run_id` (its frames' tag, its timeouts), on
    engine `sim` (to name the simulator's process). With `truth`, it also reads the ground
    truth (the Gymnasium environment's `info`; never a controller's)."""

    def __init__(self, run_id, sim, peer_timeout_s, startup_timeout_s, truth=False):
        self.node = Node(run_id, CONTROLLER)
        self.names = process_names(sim)
        self.peer_timeout_s, self.startup_timeout_s = peer_timeout_s, startup_timeout_s
        self.wake = self.node.wake(CONTROLLER)
        self.wake.names = self.names
        # Inputs before outputs: the command publisher tells the simulator this controller is up.
        self.sensed = self.node.inbox(SENSED_STATE, frames.SimState)
        self.truths = self.node.inbox(GROUND_TRUTH, frames.GroundTruth) if truth else None
        self.rejections = self.node.outbox(CONTROLLER_REJECTIONS, frames.RejectionReport,
                                           consumers(CONTROLLER_REJECTIONS))
        self.commands = self.node.outbox(COMMAND, frames.JointCommand, consumers(COMMAND))
        self.command_wakes = woken_by(COMMAND)
        self.node.notifier(SIMULATOR).notify()
        settle()
        self.counts = {key: 0 for key in frames.REJECTION_KEYS}
        self.last_seq = None
        self.processed = 0

    def next_state(self, started=None):
        """The next sensed state of this run: (its sample, the frame in shared memory, when it
        was received). Delete the sample once answered. `started`, while the first state is
        awaited, says whether the run's launcher is still going (the environment's)."""
        timeout = self.startup_timeout_s if self.processed == 0 else self.peer_timeout_s
        awaited = 0 if self.last_seq is None else self.last_seq + 1

        def ready():
            while (sample := self.sensed.receive()) is not None:
                state = sample.payload().contents
                header = state.header
                if header.run_tag != self.node.run_tag:
                    self.counts[OTHER_RUN] += 1
                elif self.last_seq is not None and header.seq <= self.last_seq:
                    self.counts[REPEATS] += 1
                else:
                    if self.last_seq is not None:
                        self.counts[GAPS] += header.seq - self.last_seq - 1
                    self.last_seq = header.seq
                    return sample, state, monotonic_ns()
                sample.delete()
            if started is not None and self.processed == 0 and not started():
                raise TransportError("the run ended before its first state")
            return None

        found = self.wake.wait_until(timeout, ready)
        if found is None:
            raise PeerSilent(f"no {SENSED_STATE} for cycle {awaited} within {timeout} s: "
                             f"{self.names[SENSED_PRODUCER]} stopped answering")
        self.processed += 1
        return found

    def truth(self, seq):
        """The ground truth of cycle `seq` (published before its state), or None."""
        found = None
        while (frame := self.truths.take()) is not None:
            if frame.header.run_tag == self.node.run_tag and frame.header.seq == seq:
                found = frame
        return found

    def answer(self, state, targets, received_ns, flags=0, reference=None, planned_force_n=None, keep=False):
        """Sends the command answering `state`: `targets` (17 joint angles, rad), and the
        reference pose and planned forces it carries for the log; with `keep`, returns a copy
        of the command's frame (the environment's metrics need it)."""
        sample, command = self.commands.loan()
        header = command.header
        source = state.header
        header.seq, header.sim_time_ns, header.run_tag = source.seq, source.sim_time_ns, source.run_tag
        header.phase, header.flags, header.recv_time_ns = source.phase, flags, received_ns
        targets = np.ascontiguousarray(targets, dtype=np.float64)
        ctypes.memmove(ctypes.addressof(command.target_joint_angles_rad), targets.ctypes.data, JOINT_BYTES)
        if reference is None:
            command.reference_pose_palm = state.object_pose_palm
        else:
            pose = np.concatenate(reference).astype(np.float64)
            ctypes.memmove(ctypes.addressof(command.reference_pose_palm), pose.ctypes.data, POSE_BYTES)
        if planned_force_n is not None:
            command.planned_force_n[:] = [float(v) for v in planned_force_n]
        kept = frames.JointCommand.from_buffer_copy(command) if keep else None
        header.send_time_ns = monotonic_ns()
        self.commands.send_loaned(sample, wake=self.command_wakes)
        return kept

    def finish(self):
        """At the last state: the rejection counts, to the recorder."""
        header = frames.FrameHeader(run_tag=self.node.run_tag, phase=frames.PHASE_DONE, send_time_ns=monotonic_ns())
        report = frames.RejectionReport(header=header, **self.counts)
        self.rejections.send(report, wake=woken_by(CONTROLLER_REJECTIONS))

    def close(self):
        self.node.close()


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
