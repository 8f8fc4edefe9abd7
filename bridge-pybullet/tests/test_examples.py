"""The examples of docs/python.md do what the docs say: the numpy planner gives inhand's plans,
the residual policy runs an episode through the wrapper."""

import os
import pathlib
import subprocess
import sys

import numpy as np

import inhand_controller
from bridge_pybullet.log import read_log

from conftest import REPO

EXAMPLES = REPO / "bridge-pybullet" / "examples"
sys.path.insert(0, str(EXAMPLES))

import paper_planner  # noqa: E402
import residual  # noqa: E402


def test_the_numpy_planner_plans_as_inhands_on_a_recorded_episode(inhand, tmp_path):
    subprocess.run([inhand, "run", f"--out={tmp_path}", "--object=box", "--pos-noise=0.005", "--force-noise=0.3",
                    "--seed=3"], check=True, capture_output=True)
    tips = read_log(tmp_path / "episode.log").sensed["fingertips"]
    compared = 0
    for points, used in zip(tips["location_palm_m"], tips["in_contact"] != 0):
        if used.sum() < 2:
            continue
        try:
            theirs = inhand_controller.plan_forces(points.tolist(), used.tolist(), 2.0)
        except ValueError:
            theirs = None
        try:
            mine = paper_planner.plan_forces(points, used, 2.0)
        except ValueError:
            mine = None
        assert (mine is None) == (theirs is None)
        if mine is None:
            continue
        for a, b in zip(mine, theirs):
            assert np.allclose(a, b, atol=1e-6), (a, b)
        directions, magnitudes, _ = mine
        assert np.allclose((directions * magnitudes[:, None]).sum(axis=0), 0.0, atol=1e-9), "the net force is zero"
        compared += 1
    assert compared > 2000


def test_the_residual_example_runs_an_episode(inhand, monkeypatch):
    monkeypatch.setenv("INHAND_BIN", inhand)
    total, info = residual.episode(0.2)
    assert info["failure"] is None and total > 0


def test_the_examples_scripts_run(inhand, tmp_path):
    subprocess.run([inhand, "run", f"--out={tmp_path}"], check=True, capture_output=True)
    out = subprocess.run([sys.executable, str(EXAMPLES / "paper_planner.py"), str(tmp_path / "episode.log")],
                         check=True, capture_output=True, text=True).stdout
    assert "plans, numpy and inhand's differ by at most" in out
    assert pathlib.Path(EXAMPLES / "hold.py").is_file()


def test_the_random_policy_on_random_objects_leaves_nothing_behind(inhand):
    out = subprocess.run([sys.executable, str(EXAMPLES / "random_policy.py"), "--episodes", "3"],
                         check=True, capture_output=True, text=True, env={**os.environ, "INHAND_BIN": inhand}).stdout
    assert out.startswith("3 episodes") and "processes left 0; files left in /dev/shm 0" in out, out
