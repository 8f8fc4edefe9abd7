"""Compares two sets of runs of the same episodes, side by side: for every run directory name
in both, the max tracking error ratio of each, their difference, and the largest distance
between the two true object trajectories over the manipulate phase divided by the motion's
scale (position for translations and the figure eight, angle for rotations, as `inhand
crossval` measures engines against each other).

    bridge-pybullet/.venv/bin/python scripts/compare_runs.py DIR_A DIR_B

DIR_A and DIR_B each hold run directories of the same names (what `inhand run --out` wrote).
"""

import json
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "bridge-pybullet"))
from bridge_pybullet import frames  # noqa: E402
from bridge_pybullet.log import read_log  # noqa: E402

SCALE = {"translate-y": 0.005, "rotate-y": 0.2, "figure-eight": 0.01}


def angle_between(qa, qb):
    """Angles between unit quaternions (x, y, z, w), row by row."""
    dot = np.abs(np.sum(qa * qb, axis=1)).clip(0.0, 1.0)
    return 2.0 * np.arccos(dot)


def trajectory_difference(a, b, motion):
    ma = a.truth[a.phase == frames.PHASE_MANIPULATE]["object_pose_world"]
    mb = b.truth[b.phase == frames.PHASE_MANIPULATE]["object_pose_world"]
    n = min(len(ma), len(mb))
    if n == 0:
        return None
    if motion == "rotate-y":
        d = angle_between(ma["orientation_xyzw"][:n], mb["orientation_xyzw"][:n])
    else:
        d = np.linalg.norm(ma["position_m"][:n] - mb["position_m"][:n], axis=1)
    return float(d.max() / SCALE[motion])


def main(dir_a, dir_b):
    a_root, b_root = pathlib.Path(dir_a), pathlib.Path(dir_b)
    names = sorted(p.name for p in a_root.iterdir() if (b_root / p.name / "summary.json").exists())
    print("| run | max error A | max error B | B − A | trajectory difference (of the scale) |")
    print("|---|---|---|---|---|")
    worst_error, worst_trajectory = 0.0, 0.0
    for name in names:
        sa = json.loads((a_root / name / "summary.json").read_text())
        sb = json.loads((b_root / name / "summary.json").read_text())
        ea, eb = sa["max_tracking_error_ratio"], sb["max_tracking_error_ratio"]
        diff = trajectory_difference(read_log(a_root / name / "episode.log"), read_log(b_root / name / "episode.log"),
                                     sa["motion"])
        fa = "" if sa["failure"] is None else f" ({sa['failure']})"
        fb = "" if sb["failure"] is None else f" ({sb['failure']})"
        print(f"| {name} | {ea:.3f}{fa} | {eb:.3f}{fb} | {eb - ea:+.3f} | {diff:.3f} |")
        worst_error = max(worst_error, abs(eb - ea))
        worst_trajectory = max(worst_trajectory, diff or 0.0)
    print(f"\nlargest |B − A| of the max error: {worst_error:.4f}; largest trajectory difference: "
          f"{worst_trajectory:.4f} of the scale ({len(names)} runs)")


if __name__ == "__main__":
    main(*sys.argv[1:3])
