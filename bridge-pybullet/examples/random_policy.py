"""A random policy on random objects: `python examples/random_policy.py [--episodes 200]
[--sim rapier]`. Each reset draws its object (`object="random"`, the reset's seed); the policy
samples actions uniformly until the episode ends. Prints how the episodes ended, the objects
drawn, and what the runs left behind (processes, files in /dev/shm): a smoke test of the
environment's machinery, not of any controller."""

import argparse
import collections
import os
import pathlib
import subprocess
import time

import gymnasium
import numpy as np

import inhand  # noqa: F401 - registers the environment


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--sim", default=None)
    args = p.parse_args()
    shm = lambda: set(pathlib.Path("/dev/shm").glob("inhand_*"))  # noqa: E731
    before = shm()
    env = gymnasium.make("inhand/InHand-v0", object="random", sim=args.sim)
    rng = np.random.default_rng(0)
    endings, shapes, steps, started = collections.Counter(), collections.Counter(), 0, time.monotonic()
    for k in range(args.episodes):
        _, info = env.reset(seed=k)
        shapes[info["object"]["shape"]] += 1
        while True:
            _, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, 17).astype(np.float32))
            steps += 1
            if terminated or truncated:
                endings[info["failure"] or "the episode's end"] += 1
                break
    env.close()
    # This program's runs' processes (their run ids name this process: `gym<pid>x<n>`).
    left = subprocess.run(["pgrep", "-f", f"gym{os.getpid()}x"], capture_output=True, text=True).stdout.split()
    print(f"{args.episodes} episodes, {steps} steps in {time.monotonic() - started:.0f} s; endings {dict(endings)}; "
          f"objects {dict(shapes)}; processes left {len(left)}; files left in /dev/shm {len(shm() - before)}")


if __name__ == "__main__":
    main()
