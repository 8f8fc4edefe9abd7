"""The bridge's side of the protocol: the command filter rejects what the Rust simulator's
rejects, counted the same way; the phases follow the scenario's step boundaries."""

import pytest

from bridge_pybullet import frames
from bridge_pybullet.engines import ENGINES
from bridge_pybullet.process import CommandFilter, Episode


def command(seq, run_tag, targets):
    c = frames.JointCommand()
    c.header.seq, c.header.run_tag = seq, run_tag
    c.target_joint_angles_rad[:] = targets
    c.reference_pose_palm.orientation_xyzw[3] = 1.0
    return c


def test_the_command_filter_admits_only_sound_commands_of_this_cycle(scenario_of):
    scenario = scenario_of()
    limits = scenario["joint_limits_rad"]
    good = list(scenario["initial_joint_angles_rad"])
    f = CommandFilter(limits)
    assert f.admit(command(5, 7, good), run_tag=7, seq=5) is True
    assert f.admit(command(5, 8, good), run_tag=7, seq=5) is None  # another run's
    assert f.admit(command(4, 7, good), run_tag=7, seq=5) is None  # another cycle's
    nan = list(good)
    nan[3] = float("nan")
    assert f.admit(command(5, 7, nan), run_tag=7, seq=5) is False
    beyond = list(good)
    beyond[1] = limits[1][1] + 0.01
    assert f.admit(command(5, 7, beyond), run_tag=7, seq=5) is False
    at_limit = list(good)
    at_limit[1] = limits[1][1]
    assert f.admit(command(5, 7, at_limit), run_tag=7, seq=5) is True
    assert f.counts == {"other_run": 1, "repeats": 1, "non_finite": 1, "out_of_range": 1, "gaps": 0}
    # The frame that carries them to the recorder, field for field.
    report = f.report(run_tag=7)
    assert report.header.run_tag == 7 and report.header.phase == frames.PHASE_DONE
    assert {key: getattr(report, key) for key in frames.REJECTION_KEYS} == f.counts


@pytest.mark.parametrize("engine", ENGINES)
def test_phases_follow_the_scenarios_step_boundaries(scenario_of, engine):
    scenario = scenario_of("sphere", "rotate-y")
    episode = Episode(scenario, run_tag=1, engine=engine)
    try:
        p = scenario["phases"]
        assert (p["grasp_end"], p["stabilise_end"]) == (600, 1000)
        expected = {
            0: frames.PHASE_GRASP,
            p["grasp_end"] - 1: frames.PHASE_GRASP,
            p["grasp_end"]: frames.PHASE_STABILISE,
            p["stabilise_end"]: frames.PHASE_MANIPULATE,
            p["total_steps"] - 1: frames.PHASE_MANIPULATE,
            p["total_steps"]: frames.PHASE_DONE,
        }
        for seq, phase in expected.items():
            assert episode.phase_at(seq) == phase, seq
        # The object is released as the grasp phase ends, not before.
        episode.seq = p["grasp_end"] - 2
        episode.advance(scenario["initial_joint_angles_rad"])
        assert episode.scene.object_fixed
        episode.advance(scenario["initial_joint_angles_rad"])
        assert not episode.scene.object_fixed
        state, truth = episode.observe()
        assert state.header.seq == p["grasp_end"] and state.header.phase == frames.PHASE_STABILISE
        assert state.header.sim_time_ns == p["grasp_end"] * 1_000_000 and truth.object_fixed == 0
    finally:
        episode.scene.close()
