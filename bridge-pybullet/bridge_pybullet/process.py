"""The simulator's side of the lockstep protocol, as the Rust source role speaks it (`shared/runtime/src/source/lockstep.rs`), for
either engine of the bridge:
publish ground truth then state `k`, wait for the command answering `k` (and the recorder no
more than RECORDER_LAG cycles behind), ring the recorder after every RECORDER_BATCH-th command,
step. At the last state, wait for the
recorder's acknowledgement of it: the log is then complete."""

import math
import os
import time

from . import frames
from .engines import scene_class
from .transport import (
    BINARIES, COMMAND, GROUND_TRUTH, RECORDER_ACK, RECORDER_BATCH, RECORDER_LAG, SIM_STATE,
    SIMULATOR_REJECTIONS, Node, awaited_by_the_simulator, consumers, settle, woken_by,
    PeerSilent, PeersNotUp, TransportError, monotonic_ns,
)


class SimulatorError(Exception):
    pass


class Episode:
    """One episode in one of the bridge's engines: time, phases (from the scenario's step
    boundaries) and frames."""

    def __init__(self, scenario, run_tag, engine="pybullet"):
        self.scene = scene_class(engine)(scenario)
        self.phases = scenario["phases"]
        self.step_s = scenario["step_s"]
        self.run_tag = run_tag
        self.seq = 0

    def phase_at(self, seq):
        p = self.phases
        if seq >= p["total_steps"]:
            return frames.PHASE_DONE
        if seq < p["grasp_end"]:
            return frames.PHASE_GRASP
        if seq < p["stabilise_end"]:
            return frames.PHASE_STABILISE
        return frames.PHASE_MANIPULATE

    def observe(self):
        """The sensed state and ground truth of the current step, as new frames."""
        return self.observe_into(frames.SimState(), frames.GroundTruth())

    def observe_into(self, state, truth):
        """Writes the current step's sensed state and ground truth into `state` and `truth`
        (zeroed frames: the loop's loaned samples, written in place)."""
        header = frames.FrameHeader(
            seq=self.seq,
            sim_time_ns=round(self.seq * self.step_s * 1e9),
            run_tag=self.run_tag,
            phase=self.phase_at(self.seq),
        )
        self.scene.sense(state, truth)
        state.header = header
        # The simulator's readings are of this instant.
        state.tactile_time_ns = header.sim_time_ns
        state.pose_time_ns = header.sim_time_ns
        truth.header = header
        return state, truth

    def advance(self, targets):
        was = self.phase_at(self.seq)
        self.scene.command(targets)
        self.scene.step()
        self.seq += 1
        if was == frames.PHASE_GRASP and self.phase_at(self.seq) != frames.PHASE_GRASP:
            self.scene.set_object_fixed(False)


class CommandFilter:
    """Commands of this run, for the cycle at hand, finite and within the joint limits; the
    others are counted (as `validate::RejectCounts`) and never applied."""

    def __init__(self, limits):
        self.limits = limits
        self.counts = {key: 0 for key in frames.REJECTION_KEYS}

    def admit(self, command, run_tag, seq):
        """True to apply, False for a corrupt answer to `seq` (hold), None for another run's or cycle's."""
        if command.header.run_tag != run_tag:
            self.counts["other_run"] += 1
            return None
        if command.header.seq != seq:
            self.counts["repeats"] += 1
            return None
        pose = command.reference_pose_palm
        parts = (command.target_joint_angles_rad, pose.position_m, pose.orientation_xyzw, command.planned_force_n)
        if not all(all(map(math.isfinite, part)) for part in parts):
            self.counts["non_finite"] += 1
            return False
        slack = 1e-9
        if not all(lo - slack <= t <= hi + slack for t, (lo, hi) in zip(command.target_joint_angles_rad, self.limits)):
            self.counts["out_of_range"] += 1
            return False
        return True

    def report(self, run_tag):
        """The counts as the frame that carries them to the recorder."""
        header = frames.FrameHeader(run_tag=run_tag, phase=frames.PHASE_DONE, send_time_ns=monotonic_ns())
        return frames.RejectionReport(header=header, **self.counts)


def run(scenario, args):
    """Runs one episode in lockstep; returns the number of cycles."""
    node = Node(args.run_id)
    filter_ = CommandFilter(scenario["joint_limits_rad"])
    try:
        return _lockstep(node, scenario, args, filter_)
    finally:
        node.close()


def _lockstep(node, scenario, args, filter_):
    wake = node.wake("simulator")
    commands = node.inbox(COMMAND, frames.JointCommand)
    acks = node.inbox(RECORDER_ACK, frames.FrameHeader)
    truths = node.outbox(GROUND_TRUTH, frames.GroundTruth, consumers(GROUND_TRUTH))
    rejections = node.outbox(SIMULATOR_REJECTIONS, frames.RejectionReport, consumers(SIMULATOR_REJECTIONS))
    states = node.outbox(SIM_STATE, frames.SimState, consumers(SIM_STATE))
    episode = Episode(scenario, node.run_tag, args.sim)
    _wait_for_peers(node, wake, args.startup_timeout_ms / 1000)
    settle()
    recorder = node.notifier("recorder")
    peer_timeout_s = args.peer_timeout_ms / 1000
    acked = [None]

    def drain_acks():
        while (ack := acks.take()) is not None:
            if ack.run_tag == node.run_tag:
                acked[0] = ack.seq if acked[0] is None else max(acked[0], ack.seq)

    # Whom each step's frames wake, by whether it is the last: read from the graph once.
    truth_wakes = {last: woken_by(GROUND_TRUTH, last=last) for last in (False, True)}
    state_wakes = {last: woken_by(SIM_STATE, last=last) for last in (False, True)}
    command_received_ns = 0
    applied = list(episode.scene.joint_angles())
    trace = Trace.from_environment()
    while True:
        # Zero-copy: the frames are written straight into the loaned samples.
        truth_sample, truth = truths.loan()
        state_sample, state = states.loan()
        episode.observe_into(state, truth)
        trace.state(state, truth)
        state.header.recv_time_ns = truth.header.recv_time_ns = command_received_ns
        seq, done = state.header.seq, state.header.phase == frames.PHASE_DONE
        if done:
            # Every command has been filtered: the counts are final.
            rejections.send(filter_.report(node.run_tag), wake=woken_by(SIMULATOR_REJECTIONS, last=True))
        truth.header.send_time_ns = monotonic_ns()
        truths.send_loaned(truth_sample, wake=truth_wakes[done])
        state.header.send_time_ns = monotonic_ns()
        states.send_loaned(state_sample, wake=state_wakes[done])

        def silent(what, who):
            return PeerSilent(f"no {what} for cycle {seq} within {peer_timeout_s} s: {who} stopped answering")

        if done:
            def logged():
                drain_acks()
                return True if acked[0] is not None and acked[0] >= seq else None

            if wake.wait_until(peer_timeout_s, logged) is None:
                raise silent("recorder acknowledgement", BINARIES["recorder"])
            return seq

        answer = [None]

        def recorder_close():
            return seq < RECORDER_LAG or (acked[0] is not None and acked[0] + RECORDER_LAG >= seq)

        def answered():
            # As few binding calls as the protocol needs: the acknowledgements are read only
            # when the recorder might be too far behind, and commands only until this cycle's.
            nonlocal command_received_ns
            if not recorder_close():
                drain_acks()
            while answer[0] is None and (c := commands.take()) is not None:
                verdict = filter_.admit(c, node.run_tag, seq)
                if verdict is not None:
                    command_received_ns = monotonic_ns()
                    answer[0] = list(c.target_joint_angles_rad) if verdict else applied
            return answer[0] if answer[0] is not None and recorder_close() else None

        # The controller cannot have answered a state just sent: wait before the first look.
        targets = wake.wait_until(peer_timeout_s, answered, wait_first=True)
        if targets is None:
            if answer[0] is None:
                raise silent(COMMAND, BINARIES["controller"])
            raise silent("recorder acknowledgement", BINARIES["recorder"])
        if seq % RECORDER_BATCH == RECORDER_BATCH - 1:
            recorder.notify()
        trace.targets(seq, targets, state.joint_angles_rad)
        applied = targets
        episode.advance(targets)


class Trace:
    """`INHAND_BRIDGE_TRACE=FILE`: every `INHAND_BRIDGE_TRACE_EVERY`-th (100th) step's object,
    contacts, collisions and servo errors, as text, for diagnosing the physics."""

    def __init__(self, file, every):
        self.file, self.every = file, every

    @classmethod
    def from_environment(cls):
        path = os.environ.get("INHAND_BRIDGE_TRACE")
        return cls(open(path, "w") if path else None, int(os.environ.get("INHAND_BRIDGE_TRACE_EVERY", "100")))

    def _wanted(self, seq):
        return self.file is not None and seq % self.every == 0

    def state(self, state, truth):
        if not self._wanted(state.header.seq):
            return
        tips = " ".join(f"{'+' if t.in_contact else '-'}{t.force_n:.2f}" for t in state.fingertips)
        p = truth.object_pose_world.position_m
        self.file.write(
            f"{state.header.seq:5} phase {state.header.phase} obj [{p[0]:+.4f} {p[1]:+.4f} {p[2]:+.4f}] f {tips} "
            f"coll {truth.finger_collisions} nontip {truth.non_tip_object_contacts} "
            f"q {' '.join(f'{x:+.3f}' for x in truth.object_pose_world.orientation_xyzw)} "
            f"w {' '.join(f'{x:+.2f}' for x in truth.object_angular_velocity_rad_s)}\n"
        )

    def targets(self, seq, targets, measured):
        if self._wanted(seq):
            self.file.write("   targets-q " + " ".join(f"{t - q:+.3f}" for t, q in zip(targets, measured)) + "\n")


def _wait_for_peers(node, wake, timeout_s):
    """Until every peer the topology names has its first publisher (each creates its
    subscribers first, so its publisher means it is ready)."""
    ctypes_of = {"SimState": frames.SimState, "JointCommand": frames.JointCommand, "FrameHeader": frames.FrameHeader,
                 "GroundTruth": frames.GroundTruth, "RejectionReport": frames.RejectionReport}
    started = time.monotonic()
    while True:
        missing = [BINARIES[component] for component, topic, frame in awaited_by_the_simulator()
                   if node.publishers(topic, ctypes_of[frame]) == 0]
        if not missing:
            return
        if time.monotonic() - started > timeout_s:
            raise PeersNotUp(f"{', '.join(missing)} not up after {timeout_s} s")
        wake.wait(0.1)
