"""A residual policy on inhand's controller: inhand's targets (its Python module, the same code
as its process) plus a small correction, here a proportional pull of the fingers' targets
towards the measured angles while manipulating (damping the servos' lag), in the Gymnasium
environment through its residual wrapper.

    python bridge-pybullet/examples/residual.py [GAIN]"""

import sys

import gymnasium
import numpy as np

import inhand  # noqa: F401 - registers inhand/InHand-v0
from inhand.env import ResidualOnInhand

MANIPULATE = 2  # the observation's phase number


def policy(observation, gain, scale_rad):
    """The residual, in [-1, 1] (× scale_rad on each target)."""
    if observation["phase"] != MANIPULATE:
        return np.zeros(17)
    pull = gain * (observation["joint_angles_rad"] - observation["inhand_targets_rad"])
    return np.clip(pull / scale_rad, -1.0, 1.0)


def episode(gain, seed=1, scale_rad=0.05, **make):
    env = ResidualOnInhand(gymnasium.make("inhand/InHand-v0", **make), scale_rad=scale_rad)
    observation, info = env.reset(seed=seed)
    total = 0.0
    while True:
        observation, reward, terminated, truncated, info = env.step(policy(observation, gain, scale_rad))
        total += reward
        if terminated or truncated:
            break
    env.close()
    return total, info


if __name__ == "__main__":
    gain = float(sys.argv[1]) if len(sys.argv) > 1 else 0.2
    for g in (0.0, gain):
        total, info = episode(g)
        print(f"gain {g}: return {total:.1f}, failure {info['failure']}, "
              f"tracking error ratio at the end {info['tracking_error_ratio']:.3f}")
