"""`python -m inhand.controller`: your Python class as a run's controller process
(`inhand run --controller python:MODULE:CLASS`), with the command line of every component
binary plus `--inhand`, the inhand binary that describes the episode.

The class is made with no arguments; `reset(episode)` gets the object-blind `Episode`, and
`step(sensed)` a `Sensed` (numpy views of the frame, valid during the call) and returns 17
joint targets (rad, in the order of `episode.joint_names`). The process speaks the lockstep
protocol for it: a state that fails the frame checks is answered by holding (and counted), as
inhand's controller process does; an exception of the class ends the run, its traceback
written to the run directory."""

import argparse
import importlib
import importlib.util
import pathlib
import sys
import traceback

import numpy as np

from bridge_pybullet import __main__ as bridge_cli
from bridge_pybullet import frames

from .lockstep import joint_targets_problem

TRACEBACK_FILE = "controller-traceback.txt"


class UserError(Exception):
    """The user's class raised, or answered with something that is not 17 targets."""


def load_class(module, name):
    """The class `name` of `module` (a module on the path, or a .py file)."""
    try:
        if module.endswith(".py"):
            spec = importlib.util.spec_from_file_location(pathlib.Path(module).stem, module)
            if spec is None:
                raise bridge_cli.BadInput(f"{module}: not a Python file")
            loaded = importlib.util.module_from_spec(spec)
            sys.modules[spec.name] = loaded
            spec.loader.exec_module(loaded)
        else:
            loaded = importlib.import_module(module)
    except bridge_cli.BadInput:
        raise
    except Exception as e:  # noqa: BLE001 - an import that fails is the user's input
        raise bridge_cli.BadInput(f"cannot import {module}: {type(e).__name__}: {e}") from e
    cls = getattr(loaded, name, None)
    if not isinstance(cls, type):
        raise bridge_cli.BadInput(f"{module} has no class {name}")
    for method in ("reset", "step"):
        if not callable(getattr(cls, method, None)):
            raise bridge_cli.BadInput(f"{module}:{name} has no {method} method")
    return cls


def spec_of(choice, contract):
    """(module, class) of a `--controller python:MODULE:CLASS` value."""
    prefix = contract["python_controller_prefix"]
    if not choice.startswith(prefix) or ":" not in choice[len(prefix):]:
        raise bridge_cli.BadInput(f"controller {choice!r}: this process runs python:MODULE:CLASS controllers")
    module, name = choice[len(prefix):].rsplit(":", 1)
    return module, name


def process_name(contract, module, name):
    return contract["python_controller_name"].format(**{"module": module, "class": name})


class Runner:
    """The user's instance, called as the protocol needs: its failures become UserError with
    the traceback written to the run directory."""

    def __init__(self, instance, name, out):
        self.instance, self.name, self.out = instance, name, out

    def call(self, method, *args, cycle=None):
        try:
            return getattr(self.instance, method)(*args)
        except Exception as e:  # noqa: BLE001 - the user's code may raise anything
            where = "" if cycle is None else f" at cycle {cycle}"
            path = pathlib.Path(self.out) / TRACEBACK_FILE
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(traceback.format_exc())
                kept = f" (traceback in {path})"
            except OSError:
                kept = ""
            raise UserError(f"{self.name}.{method} raised {type(e).__name__}: {e}{where}{kept}") from e

    def targets(self, sensed, seq):
        returned = self.call("step", sensed, cycle=seq)
        # Non-finite targets go on: the simulator's command filter refuses and counts them.
        problem = joint_targets_problem(returned, finite=False)
        if problem is not None:
            raise UserError(f"{self.name}.step returned {problem} at cycle {seq}: not {frames.JOINTS} joint targets")
        return np.asarray(returned, dtype=np.float64).reshape(frames.JOINTS)



def run(args, inhand, contract):
    from .episode import Episode, brief_of, reference_of
    from .lockstep import ControllerLink, hold
    from .sensed import Sensed

    module, name = spec_of(args.controller, contract)
    cls = load_class(module, name)
    episode = Episode.from_brief(brief_of(inhand, args), args.run_id, int(args.seed))
    out = args.out or "."
    try:
        instance = cls()
    except Exception as e:  # noqa: BLE001
        raise UserError(f"{name}() raised {type(e).__name__}: {e}") from e
    runner = Runner(instance, name, out)
    runner.call("reset", episode)
    link = ControllerLink(args.run_id, args.sim, args.peer_timeout_ms / 1000, args.startup_timeout_ms / 1000,
                          events=args.events)
    reference = reference_of(episode)
    limits = episode.joint_limits_rad
    last = None
    # The reference a held command carries: the last sound state's (a corrupt pose is no reference).
    last_reference = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    sensed = Sensed.at(link.link.state_address)
    state = link.state
    try:
        while True:
            # A state that fails the frame checks is counted by the link and answered by holding.
            problem = link.next_state()
            if link.done:
                link.finish()
                return link.processed
            seq = state.header.seq
            flags = 0
            if problem is None:
                targets = runner.targets(sensed, seq)
                pose = state.object_pose_palm
                last_reference = reference.at(state.header.phase, state.header.sim_time_ns,
                                              [*pose.position_m, *pose.orientation_xyzw])
            else:
                targets, flags = hold(last, state, limits), frames.COMMAND_FLAG_HELD
            link.answer(targets, flags=flags, reference=last_reference)
            last = targets
    finally:
        link.close()


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    # The contract comes from the inhand binary, the one option read before it.
    early = argparse.ArgumentParser(add_help=False)
    early.add_argument("--inhand")
    known = early.parse_known_args(argv)[0]
    binary = "python controller"
    try:
        inhand = bridge_cli.find_inhand(known.inhand)
        contract = bridge_cli.inhand_json(inhand, ["contract", "--json"])
        parser = bridge_cli.parser(contract)
        # The bridge's parser defaults to its own engine; a controller runs beside any.
        from .options import RunOptions

        parser.set_defaults(sim=RunOptions(contract).sim)
        args = parser.parse_args(argv)
        module, name = spec_of(args.controller, contract)
        binary = process_name(contract, module, name)
        if args.run_id is None:
            raise bridge_cli.BadInput("the run id is required: every component of one run must be given the same id")
        args.peer_timeout_ms, args.startup_timeout_ms = int(args.peer_timeout_ms), int(args.startup_timeout_ms)
        cycles = run(args, inhand, contract)
    except Exception as e:  # noqa: BLE001 - one line naming the cause, never a traceback
        print(f"{binary}: error: {e}", file=sys.stderr)
        return bridge_cli.exit_code(e)
    print(f"{binary}: episode done, {cycles} states answered", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
