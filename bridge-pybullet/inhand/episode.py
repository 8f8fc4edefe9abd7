"""What a controller knows of its episode (`inhand episode`, object-blind), and the reference
pose it derives from it, as inhand's controller does: held where the object was released,
then the task's displacement of where the manipulation began."""

import json
from dataclasses import dataclass

import numpy as np

from bridge_pybullet import __main__ as bridge_cli


@dataclass
class Episode:
    """An episode as its controller sees it. Units: seconds, radians, metres, m/s²."""

    run_id: str
    seed: int
    task: str
    reference: str
    step_s: float
    phases: dict
    episode_s: float
    joint_names: list
    joint_limits_rad: np.ndarray  # (17, 2): low, high
    finger_names: list
    palm_in_world: tuple  # (position (3,), quaternion xyzw (4,))
    displacement_m: np.ndarray  # (manipulate cycles, 3), world axes
    displacement_xyzw: np.ndarray  # (manipulate cycles, 4), about a world axis
    gravity_m_s2: np.ndarray
    config: dict

    @classmethod
    def from_brief(cls, brief, run_id, seed):
        palm = brief["palm_in_world"]
        return cls(
            run_id=run_id,
            seed=seed,
            task=brief["task"],
            reference=brief["reference"],
            step_s=brief["step_s"],
            phases=brief["phases"],
            episode_s=brief["episode_s"],
            joint_names=brief["joint_names"],
            joint_limits_rad=np.array(brief["joint_limits_rad"], dtype=float),
            finger_names=brief["finger_names"],
            palm_in_world=(np.array(palm["position_m"]), np.array(palm["orientation_xyzw"])),
            displacement_m=np.array(brief["displacement"]["translation_m"], dtype=float).reshape(-1, 3),
            displacement_xyzw=np.array(brief["displacement"]["rotation_xyzw"], dtype=float).reshape(-1, 4),
            gravity_m_s2=np.array(brief["gravity_m_s2"]),
            config=brief["config"],
        )

    @property
    def config_json(self):
        """The configuration as `inhand_controller.Controller(task, config=…)` takes it."""
        return json.dumps(self.config)


def brief_of(inhand, args):
    """`inhand episode` for the run options `args` (the command line the launcher gave)."""
    options = ((flag, getattr(args, flag[2:].replace("-", "_"), None)) for flag in bridge_cli.EPISODE_OPTIONS)
    return bridge_cli.inhand_json(inhand, ["episode", *(f"{flag}={value}" for flag, value in options if value is not None)])


def quat_mul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ])


def quat_conj(q):
    return np.array([-q[0], -q[1], -q[2], q[3]])


def rotate(q, v):
    return quat_mul(quat_mul(q, np.array([v[0], v[1], v[2], 0.0])), quat_conj(q))[:3]


class Reference:
    """The reference object pose (palm frame) cycle by cycle, from the sensed pose: none while
    grasping, the pose at the release while stabilising, then the task's displacement (world
    axes, about the object's origin) of the pose where the manipulation began."""

    def __init__(self, episode):
        self.episode = episode
        self.hold = None
        self.start = None

    def at(self, seq, position, orientation):
        """(position (3,), quaternion (4,)) of the reference at cycle `seq`, given the sensed pose."""
        phases = self.episode.phases
        if seq < phases["grasp_end"] or seq >= phases["total_steps"]:
            return np.asarray(position, dtype=float), np.asarray(orientation, dtype=float)
        if seq < phases["stabilise_end"]:
            if self.hold is None:
                self.hold = (np.array(position, dtype=float), np.array(orientation, dtype=float))
            return self.hold
        palm_p, palm_q = self.episode.palm_in_world
        if self.start is None:
            self.start = (palm_p + rotate(palm_q, position), quat_mul(palm_q, orientation))
        k = min(seq - phases["stabilise_end"], len(self.episode.displacement_m) - 1)
        world_p = self.start[0] + self.episode.displacement_m[k]
        world_q = quat_mul(self.episode.displacement_xyzw[k], self.start[1])
        inverse = quat_conj(palm_q)
        return rotate(inverse, world_p - palm_p), quat_mul(inverse, world_q)
