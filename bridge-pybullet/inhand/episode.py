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


def reference_of(episode):
    """The episode's reference pose, cycle by cycle, as inhand's controller derives it (the
    Rust code, `inhand_controller.Reference`): `at(phase, sim_time_ns, pose)` with the frame's
    phase number and the sensed pose (position, quaternion x, y, z, w) gives the reference's
    seven numbers; the sensed pose itself while grasping and at the end."""
    from inhand_controller import Reference

    return Reference(episode.task, episode.config_json)
