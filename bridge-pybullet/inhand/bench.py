"""`python -m inhand.bench`: the Gymnasium environment's steps per second for a trivial policy
(a constant action), beside the loop rate of inhand's own controller process in the same run,
alternated episode by episode (the machine's load drifts): medians of `--runs` episodes each.

Rows: `inhand run` with the Rust controller (futex events, the default), the same with socket
events (iceoryx2's standard events, which a tool of another language speaks), a Python
controller process (`--controller python:…`, the same trivial policy), and the environment
(both through the Rust controller link, on futexes).
Loop rates are the recorder's log's (cycles between the first and last state's send stamps,
as `inhand crossval` computes them); the environment's steps/s is `step()` calls per second of
its caller's wall time. Then where an environment step's time goes.

`--vector 1,2,4`: instead, `gymnasium.make_vec` with that many environments at once (one
synchronously, more in worker processes), each with the `ResidualOnInhand` wrapper at a zero
residual (inhand's controller, so that every episode runs its whole length), `--steps` steps
each: total steps per second."""

import argparse
import json
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from bridge_pybullet import __main__ as bridge_cli
from bridge_pybullet.log import read_log

from .lockstep import wait_for_exit
from .options import RunOptions

TRIVIAL = '''
import numpy as np


class Constant:
    def reset(self, episode):
        self.targets = episode.joint_limits_rad.mean(axis=1)

    def step(self, sensed):
        return self.targets
'''


def loop_rate(run_dir):
    log = read_log(pathlib.Path(run_dir) / "episode.log")
    stamps = log.sensed["header"]["send_time_ns"]
    seqs = log.sensed["header"]["seq"]
    return float(seqs[-1] - seqs[0]) / ((int(stamps[-1]) - int(stamps[0])) * 1e-9)


def run_process(inhand, contract, out, *args):
    """One `inhand run` into `out`; its loop rate."""
    subprocess.run([inhand, "run", *RunOptions.given(contract, out=out), *args], check=True, capture_output=True)
    return loop_rate(out)


class Timers:
    """Wall time per call of a few methods, accumulated."""

    def __init__(self):
        self.ns, self.calls = {}, {}

    def wrap(self, owner, name, label):
        method = getattr(owner, name)

        def timed(*args, **kwargs):
            start = time.perf_counter_ns()
            try:
                return method(*args, **kwargs)
            finally:
                self.ns[label] = self.ns.get(label, 0) + time.perf_counter_ns() - start
                self.calls[label] = self.calls.get(label, 0) + 1

        setattr(owner, name, timed)


def env_episode(env, seed, timers=None):
    """One whole episode at a constant action: (steps per second, the run directory)."""
    observation, _ = env.reset(seed=seed)
    if timers is not None:
        base = env.unwrapped
        timers.wrap(base, "_cycle", "the cycle in Rust (command, metrics, reward, the wait)")
        timers.wrap(base, "_observation", "build the observation")
        timers.wrap(base, "_info", "build info")
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    steps, start = 0, time.perf_counter()
    while True:
        observation, _, _, _, _ = env.step(action)
        steps += 1
        if observation["phase"] == 3:  # the last state: the episode's end
            break
    rate = steps / (time.perf_counter() - start)
    return rate, env.unwrapped.out, env.unwrapped._link.waited_s


def vector_rates(engine, counts, steps):
    """Total `step()` calls per second of `make_vec` with each count of environments."""
    import gymnasium

    from .env import ResidualOnInhand

    rates = {}
    for n in counts:
        mode = "sync" if n == 1 else "async"
        envs = gymnasium.make_vec("inhand/InHand-v0", num_envs=n, vectorization_mode=mode,
                                  wrappers=[ResidualOnInhand], sim=engine)
        envs.reset(seed=list(range(n)))
        action = np.zeros((n, *envs.single_action_space.shape), dtype=np.float32)
        start = time.perf_counter()
        for _ in range(steps):
            envs.step(action)
        rates[n] = n * steps / (time.perf_counter() - start)
        envs.close()
        print(f"  {n} environment{'s' if n > 1 else ''} ({mode}): {rates[n]:7.0f} steps/s in total", flush=True)
    return rates


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m inhand.bench", description=__doc__)
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--engine", default=None, help="the simulator's engine (default: inhand run's, rapier)")
    p.add_argument("--json", help="also write the figures to this file")
    p.add_argument("--vector", help="numbers of environments at once, e.g. 1,2,4: make_vec's total rate instead")
    p.add_argument("--steps", type=int, default=6000, help="with --vector: steps per environment")
    args = p.parse_args(argv)
    import gymnasium

    import inhand  # noqa: F401 - registers the environment

    if args.vector:
        counts = [int(n) for n in args.vector.split(",")]
        print(f"make_vec, {args.steps} steps per environment, a zero residual on inhand's controller:")
        rates = vector_rates(args.engine, counts, args.steps)
        if args.json:
            pathlib.Path(args.json).write_text(json.dumps({"steps_per_s": rates}, indent=1))
        return

    inhand_bin = bridge_cli.find_inhand(None)
    work = pathlib.Path(tempfile.mkdtemp(prefix="inhand-bench-"))
    trivial = work / "trivial.py"
    trivial.write_text(TRIVIAL)
    env = gymnasium.make("inhand/InHand-v0", sim=args.engine, out=str(work / "env"))
    contract = env.unwrapped.contract
    sim = RunOptions.given(contract, sim=args.engine)
    sockets = RunOptions.given(contract, events="socket")
    python = RunOptions.given(contract, controller=f"{contract['python_controller_prefix']}{trivial}:Constant")
    rows = {"rust controller, futex events": [], "rust controller, socket events": [],
            "python controller process (--controller python:)": [], "gymnasium env: log loop rate": [],
            "gymnasium env: step() calls/s": []}
    for k in range(args.runs):
        rows["rust controller, futex events"].append(run_process(inhand_bin, contract, work / "futex", *sim))
        rows["rust controller, socket events"].append(run_process(inhand_bin, contract, work / "socket", *sim, *sockets))
        rows["python controller process (--controller python:)"].append(
            run_process(inhand_bin, contract, work / "python", *sim, *python))
        steps_per_s, out, _ = env_episode(env, seed=k + 1)
        wait_for_exit(env.unwrapped._launcher, 60)  # the recorder completes the log
        rows["gymnasium env: step() calls/s"].append(steps_per_s)
        rows["gymnasium env: log loop rate"].append(loop_rate(out))
        print(f"round {k + 1}: " + ", ".join(f"{v[-1]:.0f}" for v in rows.values()), file=sys.stderr)
    timers = Timers()
    steps_per_s, _, waited_s = env_episode(env, seed=99, timers=timers)
    env.close()
    medians = {name: statistics.median(values) for name, values in rows.items()}
    rust = medians["rust controller, futex events"]
    print(f"{args.runs} episodes each, alternated; median cycles (steps) per second, and ÷ the Rust controller's:")
    for name, value in medians.items():
        print(f"  {name:<52} {value:7.0f}   {value / rust:4.2f}   (all: {', '.join(f'{v:.0f}' for v in rows[name])})")
    steps = timers.calls["build info"]
    per_step = {label: ns / steps / 1000 for label, ns in timers.ns.items()}
    per_step["of which the wait for the next state (the simulator and noise injector)"] = waited_s / steps * 1e6
    print(f"where an environment step's time goes (one more episode, {steps} steps, {steps_per_s:.0f} steps/s):")
    for label, us in per_step.items():
        print(f"  {label:<72} {us:6.1f} µs")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps({"runs": rows, "medians": medians,
                                                       "per_step_us": per_step},
                                                      indent=1))


if __name__ == "__main__":
    main()
