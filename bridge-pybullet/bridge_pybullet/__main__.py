"""`python -m bridge_pybullet`: the same command line as every component binary (see
`inhand-sim-rapier --help`), plus `--inhand`, the inhand binary that describes the episode."""

import argparse
import json
import os
import shutil
import subprocess
import sys

BINARY = "bridge-pybullet"


class BadInput(Exception):
    pass


def parse(argv):
    p = argparse.ArgumentParser(prog=BINARY, description=__doc__)
    p.add_argument("--run-id", required=True)
    p.add_argument("--out", default="runs/latest")
    p.add_argument("--peer-timeout-ms", type=int, default=2000)
    p.add_argument("--startup-timeout-ms", type=int, default=20000)
    p.add_argument("--realtime", action="store_true")
    p.add_argument("--rate", type=float, default=1000.0)
    p.add_argument("--spin", action="store_true")
    p.add_argument("--inject-fault", default="none")
    p.add_argument("--inject-every", type=int, default=100)
    p.add_argument("--sim", default="pybullet", choices=["pybullet"])
    p.add_argument("--object", default="cylinder")
    p.add_argument("--motion", default="translate-y")
    p.add_argument("--pos-noise", default="0")
    p.add_argument("--force-noise", default="0")
    p.add_argument("--seed", default="1")
    p.add_argument("--config")
    p.add_argument("--inhand", help="the inhand binary (default: $INHAND_BIN, then the repository's target/)")
    return p.parse_args(argv)


def find_inhand(given):
    if given:
        return given
    if os.environ.get("INHAND_BIN"):
        return os.environ["INHAND_BIN"]
    repo = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    for profile in ("release", "debug"):
        candidate = os.path.join(repo, "target", profile, "inhand")
        if os.path.isfile(candidate):
            return candidate
    found = shutil.which("inhand")
    if found:
        return found
    raise BadInput("cannot find the inhand binary: build it (cargo build --release --workspace --bins) or pass --inhand")


def inhand_json(inhand, args):
    try:
        result = subprocess.run([inhand, *args], capture_output=True, text=True)
    except OSError as e:
        raise BadInput(f"cannot run the inhand binary {inhand}: {e.strerror}") from e
    if result.returncode != 0:
        last = (result.stderr.strip().splitlines() or ["no message"])[-1]
        raise BadInput(f"{inhand} {args[0]}: {last}")
    return json.loads(result.stdout.strip().splitlines()[-1])


def scenario_of(args, inhand):
    """The protocol's layout and the episode's setup, from the inhand binary of this run."""
    from . import frames

    problems = frames.check_layout(inhand_json(inhand, ["layout", "--json"]))
    if problems:
        raise BadInput(f"frame layout mismatch with {inhand}: {problems[0]}")
    episode = ["--object", args.object, "--motion", args.motion, "--pos-noise", args.pos_noise,
               "--force-noise", args.force_noise, "--seed", args.seed, "--run-id", args.run_id]
    if args.config:
        episode += ["--config", args.config]
    scenario = inhand_json(inhand, ["scene", *episode])
    return scenario


def main(argv=None):
    args = parse(sys.argv[1:] if argv is None else argv)
    try:
        if args.realtime:
            raise BadInput("--realtime: the PyBullet bridge steps in lockstep only (use --sim rapier)")
        scenario = scenario_of(args, find_inhand(args.inhand))
        from . import process  # PyBullet and iceoryx2 load only for a real run

        if os.environ.get("INHAND_BRIDGE_PROFILE"):
            import cProfile

            profiler = cProfile.Profile()
            cycles = profiler.runcall(process.run, scenario, args)
            profiler.dump_stats(os.environ["INHAND_BRIDGE_PROFILE"])
        else:
            cycles = process.run(scenario, args)
    except BadInput as e:
        print(f"{BINARY}: error: {e}", file=sys.stderr)
        return 2
    except Exception as e:  # noqa: BLE001 - one line naming the cause, never a traceback
        print(f"{BINARY}: error: {e}", file=sys.stderr)
        return 1
    print(f"{BINARY}: episode done, {cycles} cycles", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
