"""The Gymnasium environment `inhand/InHand-v0`: a real run per episode with the environment
in the controller's place; Gymnasium's own checker, determinism per seed, vectorised runs,
and nothing left behind by `close()` or a crash."""

import os
import pathlib
import re
import signal
import subprocess
import sys
import textwrap
import time

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import inhand  # registers inhand/InHand-v0
import inhand.env
from inhand.env import InHandEnv, ResidualOnInhand, read_summary

SHM = pathlib.Path("/dev/shm")


def shared_memory():
    """inhand's files in /dev/shm, but for iceoryx2's global management (shared by every run)."""
    return {p.name for p in SHM.iterdir() if p.name.startswith("inhand_") and "global_mgmt" not in p.name}


def processes_of(pattern):
    return subprocess.run(["pgrep", "-f", pattern], capture_output=True, text=True).stdout.split()


@pytest.fixture
def leaves_nothing(inhand):
    """No process of the test's runs and no shared memory left after it (other inhand runs
    must not start meanwhile: iceoryx2's file names do not say whose they are)."""
    os.environ.setdefault("INHAND_BIN", inhand)
    before, running = shared_memory(), set(processes_of("--controller=external"))
    yield

    def left():
        return shared_memory() - before, set(processes_of("--controller=external")) - running

    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(left()):
        time.sleep(0.1)
    files, processes = left()
    assert files == set(), "shared memory left behind"
    assert processes == set(), "processes left behind"


def hold_action(env, observation):
    return env.unwrapped.action_of(observation["joint_angles_rad"])


def test_gymnasiums_checker_passes_without_a_warning(leaves_nothing):
    import warnings

    env = gymnasium.make("inhand/InHand-v0")
    assert isinstance(env.unwrapped, InHandEnv)
    # The episode's length: 3 000 cycles of the default translation, 5 500 of the figure eight.
    assert env.spec.max_episode_steps == 3000
    eight = gymnasium.make("inhand/InHand-v0", motion="figure-eight")
    assert eight.spec.max_episode_steps == 5500
    eight.close()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an infinite bound, say, fails here
        check_env(env.unwrapped, skip_render_check=True)
    env.close()
    # With pictures, the checker's render check too.
    drawn = gymnasium.make("inhand/InHand-v0", render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(drawn.unwrapped)
    drawn.close()


@pytest.mark.parametrize("sim", ["rapier", "pybullet", "mujoco"])
def test_render_draws_the_hand_and_the_object_as_they_move(leaves_nothing, sim):
    env = gymnasium.make("inhand/InHand-v0", render_mode="rgb_array", sim=sim, render_size=(160, 120))
    env.reset(seed=3)
    first = env.render()
    assert first.shape == (120, 160, 3) and first.dtype == np.uint8
    assert len(np.unique(first.reshape(-1, 3), axis=0)) > 20, "a picture of something, not a blank"
    for _ in range(200):  # the grasp closes the hand
        env.step(np.zeros(env.action_space.shape, np.float32))
    later = env.render()
    assert (first != later).any(axis=2).sum() > 500, "the picture did not change as the hand moved"
    assert (env.render() == later).all(), "the same state drew two pictures"
    env.close()
    plain = gymnasium.make("inhand/InHand-v0")
    plain.reset(seed=3)
    assert plain.render() is None
    plain.close()
    with pytest.raises(ValueError, match="render_mode 'human'"):
        gymnasium.make("inhand/InHand-v0", render_mode="human")


def test_a_random_object_is_drawn_from_the_resets_seed(leaves_nothing):
    env = gymnasium.make("inhand/InHand-v0", object="random")
    drawn = {}
    for seed in (3, 4, 3):
        _, info = env.reset(seed=seed)
        drawn.setdefault(seed, []).append(info["object"])
        for _ in range(5):
            env.step(env.action_space.sample() * 0.0)
    env.close()
    assert drawn[3][0] == drawn[3][1], "the same seed, the same object"
    assert drawn[3][0] != drawn[4][0], "another seed, another object"
    assert set(drawn[3][0]) == {"shape", "dimensions_m", "mass_kg", "friction"}


def test_randomize_draws_each_episode_within_its_ranges_from_the_resets_seed(leaves_nothing):
    randomize = {"mass_kg": (0.05, 0.08), "friction": (0.9, 1.0), "thickness_m": (0.04, 0.045),
                 "pos_noise": (0.0, 0.004), "force_noise": (0.1, 0.2), "gravity": ["axis", "palm-down"],
                 "sensor": ["ideal", "realistic"]}
    env = gymnasium.make("inhand/InHand-v0", object="random", randomize=randomize)
    seen = []
    for seed in (1, 2, 1, 3, 4, 5):
        _, info = env.reset(seed=seed)
        drawn, obj = info["drawn"], info["object"]
        assert 0.05 <= obj["mass_kg"] <= 0.08 and 0.9 <= obj["friction"] <= 1.0, obj
        thickness = obj["dimensions_m"][1] if obj["shape"] == "box" else 2 * obj["dimensions_m"][0]
        assert 0.04 <= thickness <= 0.045 + 1e-12, obj
        assert 0.0 <= drawn["pos_noise"] <= 0.004 and 0.1 <= drawn["force_noise"] <= 0.2, drawn
        assert drawn["gravity"] in randomize["gravity"] and drawn["sensor"] in randomize["sensor"], drawn
        # The run is what was drawn: its summary names the episode's noise after the next reset.
        seen.append((obj, drawn))
    assert seen[0] == seen[2], "the same seed draws the same episode"
    assert seen[0] != seen[1]
    assert len({d["gravity"] for _, d in seen}) == 2 and len({d["sensor"] for _, d in seen}) == 2
    env.close()
    for wrong, words in [({"mass": (1, 2)}, "randomize ['mass']"), ({"friction": (1.0, 0.5)}, "LOW <= HIGH"),
                         ({"gravity": "axis"}, "a list of values")]:
        with pytest.raises(ValueError, match=re.escape(words)):
            gymnasium.make("inhand/InHand-v0", object="random", randomize=wrong)
    with pytest.raises(ValueError, match='need object="random"'):
        gymnasium.make("inhand/InHand-v0", randomize={"mass_kg": (0.1, 0.2)})


def test_the_rewards_weights_and_its_sparse_variant_are_keywords(leaves_nothing):
    with pytest.raises(ValueError, match="reward_weights"):
        gymnasium.make("inhand/InHand-v0", reward_weights={"speed": 1.0})
    env = gymnasium.make("inhand/InHand-v0", sparse_reward=True)
    observation, _ = env.reset(seed=1)
    rewards = []
    while True:
        observation, reward, terminated, truncated, _ = env.step(hold_action(env, observation))
        rewards.append(reward)
        if terminated or truncated:
            break
    env.close()
    # Zero every cycle; at the end 1 for a success, 0 otherwise (holding is no success).
    assert set(rewards[:-1]) == {0.0} and rewards[-1] in (0.0, 1.0)


def test_two_resets_with_one_seed_give_the_same_observations_and_another_seed_does_not(leaves_nothing):
    env = gymnasium.make("inhand/InHand-v0", object="box", pos_noise=0.003, force_noise=0.2)

    def episode(seed):
        observation, _ = env.reset(seed=seed)
        seen = [observation]
        for _ in range(500):
            observation, _, terminated, truncated, _ = env.step(hold_action(env, observation) * 0.5)
            seen.append(observation)
            assert not truncated
            if terminated:
                break
        return seen

    first, again, other = episode(7), episode(7), episode(8)
    env.close()
    assert len(first) == len(again) > 400
    for k, (a, b) in enumerate(zip(first, again)):
        for key in a:
            assert np.array_equal(a[key], b[key]), f"step {k}: {key} differs"
    assert any(not np.array_equal(a["tip_forces_n"], b["tip_forces_n"]) for a, b in zip(first, other))


def test_inhands_controller_as_a_zero_residual_manipulates_as_its_process_does(leaves_nothing, inhand, tmp_path):
    env = ResidualOnInhand(gymnasium.make("inhand/InHand-v0", out=str(tmp_path / "env")))
    observation, info = env.reset(seed=1)
    rewards, steps = [], 0
    while True:
        observation, reward, terminated, truncated, info = env.step(np.zeros(17))
        rewards.append(reward)
        steps += 1
        if terminated or truncated:
            break
    assert truncated and not terminated and info["failure"] is None, info
    assert steps == 3000 and info["tracking_error_ratio"] < 0.2
    env.close()
    summary = read_summary(tmp_path / "env")
    # The recorder judged the episode as any run's: success, as `inhand run`'s default.
    result = subprocess.run([inhand, "run", f"--out={tmp_path / 'run'}"], capture_output=True, text=True)
    assert result.returncode == 0
    process = read_summary(tmp_path / "run")
    assert summary["success"] and process["success"]
    assert summary["controller"] == "external"
    assert abs(summary["final_error_ratio"] - process["final_error_ratio"]) < 0.01
    # Held from the release to the end, and tracking within the bound: most of a point a cycle.
    held = 3000 - 600
    assert max(rewards) <= 1.0 and 0.8 * held < sum(rewards) <= held


def test_a_failure_class_terminates_with_the_ground_truth_in_info(leaves_nothing):
    env = gymnasium.make("inhand/InHand-v0")
    try:
        observation, info = env.reset(seed=2)
        assert "object_pose_world" in info and "object_pose_world" not in observation
        # Open hand: every joint at its lower limit; the grasp fails.
        for _ in range(3000):
            observation, reward, terminated, truncated, info = env.step(-np.ones(17))
            if terminated or truncated:
                break
        assert terminated and not truncated and info["failure"] == "grasp", info
        assert reward <= 1.0 - inhand.env.REWARD_WEIGHTS["failure"]
    finally:
        env.close()


def test_an_action_of_another_shape_is_refused_and_a_nan_one_counted(leaves_nothing):
    env = gymnasium.make("inhand/InHand-v0")
    try:
        observation, _ = env.reset(seed=1)
        seq = observation["time_s"][0]
        for action, words in [(np.zeros(16), "16 values"), ("open", "a str")]:
            with pytest.raises(ValueError, match=f"step\\(\\) got {words}: an action is 17 values, shape \\(17,\\)"):
                env.step(action)
        # Nothing was sent: the episode goes on from the same state.
        observation, _, _, _, info = env.step(np.zeros(17))
        assert observation["time_s"][0] == pytest.approx(seq + 0.001) and info["non_finite_actions"] == 0
        # A NaN goes to the simulator, whose filter holds the joints; the environment counts it.
        observation, _, _, _, info = env.step(np.full(17, np.nan))
        assert observation["time_s"][0] == pytest.approx(seq + 0.002) and info["non_finite_actions"] == 1
    finally:
        env.close()


def test_four_environments_run_at_once_and_clean_up(leaves_nothing):
    envs = gymnasium.vector.AsyncVectorEnv([lambda: gymnasium.make("inhand/InHand-v0")] * 4)
    observations, _ = envs.reset(seed=[1, 2, 3, 4])
    assert observations["joint_angles_rad"].shape == (4, 17)
    for _ in range(200):
        observations, rewards, terminated, truncated, infos = envs.step(np.zeros((4, 17), dtype=np.float32))
        assert rewards.shape == (4,)
    times = observations["time_s"][:, 0]
    assert np.all(times > 0.19)
    envs.close()


CRASHING_ENV = textwrap.dedent("""
    import os, signal, sys
    import gymnasium, inhand
    env = gymnasium.make("inhand/InHand-v0", out=sys.argv[1])
    env.reset(seed=1)
    for _ in range(100):
        env.step(env.action_space.sample() * 0)
    print("stepping", flush=True)
    os.kill(os.getpid(), signal.SIGKILL)
""")


def test_a_crashed_environment_leaves_no_process_and_no_shared_memory(leaves_nothing, tmp_path):
    crashed = subprocess.run([sys.executable, "-c", CRASHING_ENV, str(tmp_path / "run")], capture_output=True,
                             text=True, timeout=120)
    assert crashed.returncode == -signal.SIGKILL and "stepping" in crashed.stdout, crashed.stderr
    # Its run notices the dead controller, ends, and the launcher removes what the dead left
    # (the fixture waits for both and checks).
    deadline = time.monotonic() + 30
    while processes_of(str(tmp_path / "run")) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert processes_of(str(tmp_path / "run")) == []
    assert "died" in (tmp_path / "run" / "launcher.log").read_text()


def test_a_run_that_cannot_start_is_named_at_once(leaves_nothing, tmp_path):
    """A run the launcher refuses (here `--rate` without `--realtime`, which the episode's brief
    does not check) ends `reset` at once, with the launcher's words."""
    env = InHandEnv(out=str(tmp_path / "run"))
    env.options.rate = 500.0  # only with --realtime: the launcher refuses it
    started = time.monotonic()
    with pytest.raises(RuntimeError, match="--rate applies only with --realtime"):
        env.reset(seed=1)
    assert time.monotonic() - started < 10
    env.close()
