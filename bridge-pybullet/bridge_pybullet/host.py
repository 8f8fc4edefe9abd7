"""The bridge's engine as a run's simulator, driven by inhand's Rust source loop
(`inhand_controller.serve_simulator`): the phases, the frames' headers, the command filter,
the recorder's batches and acknowledgements, the handshake and the dead-peer watch are the
Rust simulators' own code; the scene here only senses, takes targets and steps."""

import os

from . import frames
from .engines import library_of, scene_class


class BoundScene:
    """A scene of either engine, as the Rust loop calls it: `sense` fills the frames at the
    addresses `bind` gave (Rust's memory)."""

    def __init__(self, scene, trace):
        self.scene, self.trace = scene, trace
        self.seq = 0

    def bind(self, state_address, truth_address):
        self.state = frames.SimState.from_address(state_address)
        self.truth = frames.GroundTruth.from_address(truth_address)

    def sense(self):
        self.scene.sense(self.state, self.truth)
        self.trace.state(self.seq, self.state, self.truth)

    def command(self, targets):
        self.trace.targets(self.seq, targets, self.state.joint_angles_rad)
        self.scene.command(targets)

    def step(self):
        self.scene.step()
        self.seq += 1

    def set_object_fixed(self, fixed):
        self.scene.set_object_fixed(fixed)


def run(scenario, argv, process, engine):
    """Runs one episode of the run `argv` describes (every run option, as the launcher spells
    them) on `engine`'s scene of `scenario`; returns the number of cycles."""
    from inhand_controller import serve_simulator

    scene = BoundScene(scene_class(engine)(scenario), Trace.from_environment())
    return serve_simulator(process, argv, scene, library=library_of(engine))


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

    def state(self, seq, state, truth):
        if not self._wanted(seq):
            return
        tips = " ".join(f"{'+' if t.in_contact else '-'}{t.force_n:.2f}" for t in state.fingertips)
        p = truth.object_pose_world.position_m
        self.file.write(
            f"{seq:5} obj [{p[0]:+.4f} {p[1]:+.4f} {p[2]:+.4f}] f {tips} "
            f"coll {truth.finger_collisions} nontip {truth.non_tip_object_contacts} "
            f"q {' '.join(f'{x:+.3f}' for x in truth.object_pose_world.orientation_xyzw)} "
            f"w {' '.join(f'{x:+.2f}' for x in truth.object_angular_velocity_rad_s)}\n"
        )

    def targets(self, seq, targets, measured):
        if self._wanted(seq):
            self.file.write("   targets-q " + " ".join(f"{t - q:+.3f}" for t, q in zip(targets, measured)) + "\n")
