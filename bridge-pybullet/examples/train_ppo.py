"""Trains a residual policy on inhand's controller with PPO (skrl, on JAX, CPU), in the
Gymnasium environment, and draws its learning curve.

    bash scripts/setup-rl.sh
    scripts/.venv-rl/bin/python bridge-pybullet/examples/train_ppo.py --timesteps 150000 --out runs/ppo
    # N environments at once (`gymnasium.make_vec`, each its own run), a new random object each episode:
    scripts/.venv-rl/bin/python bridge-pybullet/examples/train_ppo.py --envs 2 --object random --out runs/ppo-random

The policy sees the flattened observation (the sensed state, the reference pose, inhand's
targets) and adds up to `--scale-rad` to each of inhand's joint targets. It starts with noise
on every joint (the Gaussian policy's initial standard deviation, e^-1 of the scale), which
costs tracking and grasps; what it learns first is how much of that noise the task tolerates. Each episode's
return and outcome go to OUT/episodes*.csv (one file per environment); the curve to
OUT/learning_curve.svg, beside the zero residual's mean return over `--baseline-episodes`
episodes on seeds no training episode starts from (10 000 on)."""

import argparse
import csv
import os
import pathlib
import time

import gymnasium
import numpy as np

import inhand  # noqa: F401 - registers inhand/InHand-v0
from inhand.env import ResidualOnInhand


class EpisodeLog(gymnasium.Wrapper):
    """Each finished episode's return, length, failure and wall time, to a CSV file."""

    def __init__(self, env, path):
        super().__init__(env)
        # One file per process: each environment of a vector runs in its own.
        path = pathlib.Path(str(path).replace("{pid}", str(os.getpid())))
        self.file = open(path, "w", newline="")
        self.rows = csv.writer(self.file)
        self.rows.writerow(["episode", "steps_total", "return", "length", "failure", "final_tracking_error",
                            "nonfinite_actions", "wall_s"])
        self.episodes, self.steps, self.started = 0, 0, time.monotonic()

    def reset(self, **kwargs):
        self.total, self.length, self.nonfinite = 0.0, 0, 0
        return self.env.reset(**kwargs)

    def step(self, action):
        self.nonfinite += int(not np.all(np.isfinite(action)))
        observation, reward, terminated, truncated, info = self.env.step(action)
        self.total += float(reward)
        self.length += 1
        self.steps += 1
        if terminated or truncated:
            self.episodes += 1
            self.rows.writerow([self.episodes, self.steps, round(self.total, 3), self.length, info["failure"] or "",
                                info["tracking_error_ratio"], self.nonfinite, round(time.monotonic() - self.started, 1)])
            self.file.flush()
            print(f"episode {self.episodes}: return {self.total:.1f}, {self.length} steps, "
                  f"failure {info['failure']}", flush=True)
        return observation, reward, terminated, truncated, info


def baseline_return(scale_rad, out, make_kwargs, episodes):
    """The mean return of the zero residual (inhand's controller alone) over `episodes`
    episodes on seeds 10 000 on, which no training episode starts from; and how many failed."""
    env = ResidualOnInhand(gymnasium.make("inhand/InHand-v0", out=str(out), **make_kwargs), scale_rad=scale_rad)
    totals, failures = [], 0
    for k in range(episodes):
        env.reset(seed=10_000 + k)
        total = 0.0
        while True:
            _, reward, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
            total += reward
            if terminated or truncated:
                totals.append(total)
                failures += info["failure"] is not None
                break
    env.close()
    return float(np.mean(totals)), failures


def plot(csv_paths, svg_path, baseline=None, title="cylinder translate-y", envs=1):
    import matplotlib

    matplotlib.use("svg")
    import matplotlib.pyplot as plt

    rows = []
    for path in csv_paths:
        with open(path) as f:
            # Steps counted per environment: the vector's steps are their sum, in wall-time order.
            rows.extend(csv.DictReader(f))
    rows.sort(key=lambda r: float(r["wall_s"]))
    steps = np.array([int(r["steps_total"]) for r in rows]) * envs
    returns = np.array([float(r["return"]) for r in rows])
    failed = np.array([bool(r["failure"]) for r in rows])
    window = max(1, len(returns) // 10)
    smooth = np.convolve(returns, np.ones(window) / window, mode="valid")
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(steps[~failed], returns[~failed], "o", ms=3, alpha=0.5, label="episode (held)")
    ax.plot(steps[failed], returns[failed], "x", ms=4, alpha=0.7, label="episode (failed)")
    ax.plot(steps[window - 1:], smooth, "-", label=f"mean of {window}")
    if baseline is not None:
        ax.axhline(baseline, color="grey", ls="--", label="zero residual (inhand's controller)")
    ax.set_xlabel("environment steps (control cycles)")
    ax.set_ylabel("episode return")
    ax.set_title(f"PPO residual on inhand's controller, {title}")
    ax.legend()
    fig.tight_layout()
    fig.savefig(svg_path)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--timesteps", type=int, default=150_000)
    p.add_argument("--scale-rad", type=float, default=0.01)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="runs/ppo")
    p.add_argument("--envs", type=int, default=1, help="environments at once (gymnasium.make_vec, async)")
    p.add_argument("--object", default=None, help='the object (default cylinder); "random": a new one each episode')
    p.add_argument("--baseline-episodes", type=int, default=1)
    args = p.parse_args()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    from skrl.agents.jax.ppo import PPO, PPO_CFG
    from skrl.envs.wrappers.jax import wrap_env
    from skrl.memories.jax import RandomMemory
    from skrl.resources.preprocessors.jax import RunningStandardScaler
    from skrl.trainers.jax import SequentialTrainer
    from skrl.utils import set_seed
    from skrl.utils.model_instantiators.jax import deterministic_model, gaussian_model

    set_seed(args.seed)
    make_kwargs = {"object": args.object} if args.object else {}
    log = lambda env: EpisodeLog(gymnasium.wrappers.FlattenObservation(  # noqa: E731
        ResidualOnInhand(env, scale_rad=args.scale_rad)), out / "episodes-{pid}.csv")
    if args.envs == 1:
        env = wrap_env(log(gymnasium.make("inhand/InHand-v0", out=str(out / "episode"), **make_kwargs)),
                       wrapper="gymnasium")
    else:
        # Each environment its own run in a temporary directory, in its own process.
        vector = gymnasium.make_vec("inhand/InHand-v0", num_envs=args.envs, vectorization_mode="async",
                                    wrappers=[log], **make_kwargs)
        env = wrap_env(vector, wrapper="gymnasium")
    network = [{"name": "net", "input": "OBSERVATIONS", "layers": [64, 64], "activations": "tanh"}]
    models = {
        "policy": gaussian_model(observation_space=env.observation_space, action_space=env.action_space,
                                 device=env.device, clip_actions=True, initial_log_std=-1.0, min_log_std=-4.0,
                                 network=network, output="ACTIONS"),
        "value": deterministic_model(observation_space=env.observation_space, action_space=env.action_space,
                                     device=env.device, network=network, output="ONE"),
    }
    for model in models.values():
        model.init_state_dict(role="")
    memory = RandomMemory(memory_size=128, num_envs=env.num_envs, device=env.device)
    # Standardised observations and values: the observation mixes metres, radians and newtons,
    # and a cycle held is worth a point, so returns run to the hundreds (unscaled, the value
    # loss blew the policy up to non-finite actions within 150 000 steps).
    scaler = {"size": env.observation_space, "device": env.device}
    # A floor under the policy's standard deviation (shrinking its noise is what pays here) and
    # a KL bound on each update: without them, the first run's actions turned non-finite after
    # 186 000 steps.
    cfg = PPO_CFG(rollouts=128, learning_epochs=4, mini_batches=4, learning_rate=1e-4, discount_factor=0.99,
                  kl_threshold=0.02,
                  observation_preprocessor=RunningStandardScaler, observation_preprocessor_kwargs=scaler,
                  value_preprocessor=RunningStandardScaler, value_preprocessor_kwargs={"size": 1, "device": env.device})
    cfg.experiment.directory = str(out)
    cfg.experiment.write_interval = 0
    cfg.experiment.checkpoint_interval = 0
    agent = PPO(models=models, memory=memory, observation_space=env.observation_space,
                action_space=env.action_space, device=env.device, cfg=cfg)
    started = time.monotonic()
    SequentialTrainer(env=env, agents=agent, cfg={"timesteps": args.timesteps, "headless": True, "disable_progressbar": True}).train()
    print(f"{args.timesteps} steps per environment, {args.envs} at once, in {time.monotonic() - started:.0f} s")
    env.close()
    baseline, failed = baseline_return(args.scale_rad, out / "baseline", make_kwargs, args.baseline_episodes)
    print(f"zero residual: mean return {baseline:.1f} over {args.baseline_episodes} episodes, {failed} failed")
    title = "a random object each episode" if args.object == "random" else (args.object or "cylinder") + " translate-y"
    plot(sorted(out.glob("episodes-*.csv")), out / "learning_curve.svg", baseline, title, args.envs)


if __name__ == "__main__":
    main()
