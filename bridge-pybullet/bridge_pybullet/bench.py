"""`python -m bridge_pybullet.bench`: an engine's simulator step alone (no IPC), with the hand
pressing on each preset object held fixed, as `cargo bench --bench sim_step` measures rapier's:
servos + physics + tactile sensing, and the engine's physics step on its own beside it
(Bullet's `stepSimulation`, MuJoCo's `mj_step` over its substeps).

    bridge-pybullet/.venv/bin/python -m bridge_pybullet.bench [--sim pybullet|mujoco-py] [--steps N] [--inhand PATH] [--json]
"""

import argparse
import json
import statistics
import time

from . import frames
from .__main__ import find_inhand, inhand_json
from .engines import ENGINES, scene_class

# The first, middle and ring fingers' J3, J2, J1 and the thumb's THJ2: closing these presses
# every fingertip on the object.
CLOSING = (3, 6, 7, 8, 10, 11, 12, 14, 15, 16)


def median_us(samples_ns):
    return statistics.median(samples_ns) / 1000


def bench_object(engine, scenario, steps):
    scene = scene_class(engine)(scenario)
    try:
        targets = list(scenario["initial_joint_angles_rad"])
        for k in CLOSING:
            targets[k] += 0.25
        scene.command(targets)
        for _ in range(300):
            scene.step()
        state, truth = frames.SimState(), frames.GroundTruth()
        whole, physics = [], []
        for _ in range(steps):
            t0 = time.perf_counter_ns()
            scene.command(targets)
            scene.apply_servos()
            t1 = time.perf_counter_ns()
            scene.physics_step()
            t2 = time.perf_counter_ns()
            scene.sense(state, truth)
            whole.append(time.perf_counter_ns() - t0)
            physics.append(t2 - t1)
        return {
            "step_p50_us": median_us(whole),
            "physics_only_p50_us": median_us(physics),
            "touching": sum(t.in_contact for t in state.fingertips),
        }
    finally:
        scene.close()


def main(argv=None):
    p = argparse.ArgumentParser(prog="bridge_pybullet.bench", description=__doc__)
    p.add_argument("--sim", choices=ENGINES, default="pybullet")
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--inhand")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    inhand = find_inhand(args.inhand)
    results = {}
    for obj in ("sphere", "cylinder", "box"):
        results[obj] = bench_object(args.sim, inhand_json(inhand, ["scene", "--object", obj]), args.steps)
    print(f"{args.sim}:")
    print(f"{'object':<10} {'step p50 (µs)':>14} {'physics step p50 (µs)':>24} {'touching':>9}")
    for obj, r in results.items():
        print(f"{obj:<10} {r['step_p50_us']:>14.0f} {r['physics_only_p50_us']:>24.0f} {r['touching']:>9}")
    if args.json:
        print(json.dumps(results))


if __name__ == "__main__":
    main()
