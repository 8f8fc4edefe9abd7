"""`python -m bridge_pybullet`: the bridge's simulator process, PyBullet (`--sim pybullet`, the
default) or MuJoCo (`--sim mujoco-py`), with the same command line as every component binary (see
`inhand-sim-rapier --help`), plus `--inhand`, the inhand binary that describes the episode."""

import argparse
import json
import os
import shutil
import subprocess
import sys

from . import engines
from .engines import ENGINES, SIMULATORS


class BadInput(Exception):
    pass


# Exit statuses by kind, as the Rust components' (checked against `inhand contract --json`).
EXIT_CODES = {
    "success": 0,
    "internal": 1,
    "bad_input": 2,
    "peer_died": 3,
    "peer_silent": 4,
    "layout_mismatch": 5,
    "peers_not_up": 6,
}

# The run options the bridge reads itself; the others it takes and passes on, or ignores.
USED_OPTIONS = ("--run-id", "--out", "--peer-timeout-ms", "--startup-timeout-ms", "--realtime", "--sim",
                "--object", "--motion", "--pos-noise", "--force-noise", "--seed", "--config")
SCENE_OPTIONS = ("--object", "--motion", "--pos-noise", "--force-noise", "--seed", "--config", "--preset",
                 "--reference", "--gravity", "--run-id")
# The options of `inhand episode` (what a controller may know of the episode).
EPISODE_OPTIONS = ("--object", "--motion", "--pos-noise", "--force-noise", "--seed", "--config", "--preset",
                   "--reference", "--sensor", "--gravity")


def parser(contract):
    """The command line of every component, built from the contract's run options, plus `--inhand`."""
    p = argparse.ArgumentParser(prog="bridge_pybullet", description=__doc__)
    for option in contract["run_options"]:
        flag = option["flag"]
        if option["takes_value"]:
            default = "pybullet" if flag == "--sim" else option["default"]
            p.add_argument(flag, default=default, choices=option["choices"] or None)
        else:
            p.add_argument(flag, action="store_true")
    p.add_argument("--inhand", help="the inhand binary (default: $INHAND_BIN, then the repository's target/)")
    return p


def parse(argv, contract):
    args = parser(contract).parse_args(argv)
    if args.run_id is None:
        raise BadInput("--run-id is required: every component of one run must be given the same id")
    if args.sim not in ENGINES:
        raise BadInput(f"--sim {args.sim}: the bridge's engines are {', '.join(ENGINES)}")
    try:
        args.peer_timeout_ms, args.startup_timeout_ms = int(args.peer_timeout_ms), int(args.startup_timeout_ms)
    except ValueError as e:
        raise BadInput(f"--peer-timeout-ms and --startup-timeout-ms must be numbers of milliseconds: {e}") from e
    if args.out is None:
        args.out = os.path.join("runs", f"{os.path.splitext(os.path.basename(args.object))[0]}-{args.motion}-{args.seed}")
    return args


def run_argv(args, contract):
    """The run's options as parsed, as the launcher spells them (`--flag=value`): the command
    line the Rust runtime reads (the bridge's own default engine made explicit)."""
    argv = []
    for option in contract["run_options"]:
        value = getattr(args, option["flag"].lstrip("-").replace("-", "_"))
        if option["takes_value"] and value is not None:
            argv.append(f"{option['flag']}={value}")
        elif not option["takes_value"] and value is True:
            argv.append(option["flag"])
    return argv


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


def scenario_of(args, inhand, contract):
    """The episode's setup, from the inhand binary of this run, once its frame layouts are
    known to match the mirrors."""
    from . import frames

    problems = frames.check_layout(contract["layout"])
    if problems:
        raise BadInput(f"frame layout mismatch with {inhand}: {problems[0]}")
    flag_value = ((flag, getattr(args, flag[2:].replace("-", "_"))) for flag in SCENE_OPTIONS)
    episode = [f"{flag}={value}" for flag, value in flag_value if value is not None]
    return inhand_json(inhand, ["scene", *episode])


def exit_code(error):
    """The exit status of the kind of `error`, as the Rust components have them."""
    if isinstance(error, BadInput):
        return EXIT_CODES["bad_input"]
    # The Rust link's errors (inhand_controller.LinkError) name their kind.
    if getattr(error, "exit_kind", None) in EXIT_CODES:
        return EXIT_CODES[error.exit_kind]
    return EXIT_CODES["internal"]


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    # Where the contract comes from, and the engine that names this process in messages, are
    # the options read before the contract.
    early = argparse.ArgumentParser(add_help=False)
    early.add_argument("--inhand")
    early.add_argument("--sim", default="pybullet")
    known = early.parse_known_args(argv)[0]
    binary = SIMULATORS.get(known.sim, SIMULATORS["pybullet"])
    try:
        inhand = find_inhand(known.inhand)
        contract = inhand_json(inhand, ["contract", "--json"])
        args = parse(argv, contract)
        if args.realtime:
            raise BadInput(f"--realtime: {binary} steps in lockstep only (use --sim rapier)")
        try:
            engines.scene_class(args.sim)  # a missing engine is named before any port opens
        except engines.MissingEngine as e:
            raise BadInput(str(e)) from e
        scenario = scenario_of(args, inhand, contract)
        from . import host  # the engine and the runtime load only for a real run

        run = (host.run, scenario, run_argv(args, contract), binary, args.sim)
        if os.environ.get("INHAND_BRIDGE_PROFILE"):
            import cProfile

            profiler = cProfile.Profile()
            cycles = profiler.runcall(*run)
            profiler.dump_stats(os.environ["INHAND_BRIDGE_PROFILE"])
        else:
            cycles = run[0](*run[1:])
    except Exception as e:  # noqa: BLE001 - one line naming the cause, never a traceback
        print(f"{binary}: error: {e}", file=sys.stderr)
        return exit_code(e)
    print(f"{binary}: episode done, {cycles} cycles", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
