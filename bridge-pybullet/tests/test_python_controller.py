"""`inhand run --controller python:MODULE:CLASS`: a user's class in the controller's place, on
every engine, judged by the recorder as any run; its failures named as a component's are."""

import json
import os
import pathlib
import re
import signal
import subprocess
import time

import pytest

import inhand as inhand_package
from bridge_pybullet import frames as bridge_frames
from bridge_pybullet.log import read_log

from conftest import REPO, run_json

HOLD = f"python:{REPO / 'bridge-pybullet' / 'examples' / 'hold.py'}:Hold"


def run(inhand, out, *args, timeout=180):
    return subprocess.run([inhand, "run", f"--out={out}", "--peer-timeout-ms=20000", *args],
                          capture_output=True, text=True, timeout=timeout)


def summary(out):
    return json.loads((pathlib.Path(out) / "summary.json").read_text())


def write_controller(tmp_path, body, name="user_controller.py"):
    path = tmp_path / name
    path.write_text("import numpy as np\n\n" + body)
    return path


@pytest.mark.parametrize("sim", ["rapier", "pybullet", "mujoco"])
def test_the_hold_example_completes_an_episode_on_every_engine(inhand, tmp_path, sim):
    result = run(inhand, tmp_path, f"--sim={sim}", f"--controller={HOLD}")
    assert result.returncode == 0, result.stderr
    s = summary(tmp_path)
    assert (s["controller"], s["options"]["controller"], s["sim"]) == (HOLD, HOLD, sim)
    assert s["cycles"] == 3000 and s["failure"] is None, s
    # The hold grasps and keeps the object: not a tracking controller, so its final error
    # is about the whole displacement asked for.
    assert 0.9 < s["final_error_ratio"] < 1.2, s
    assert sum(s["rejected"]["controller_inputs"].values()) == 0
    assert len(read_log(tmp_path / "episode.log").sensed) == 3001


def test_a_raising_step_ends_the_run_naming_the_class_with_its_traceback_kept(inhand, tmp_path):
    path = write_controller(tmp_path, """
class Boom:
    def reset(self, episode):
        self.cycles = 0

    def step(self, sensed):
        self.cycles += 1
        if self.cycles == 100:
            raise ZeroDivisionError("no torque left")
        return np.array(sensed.joint_angles_rad)
""")
    result = run(inhand, tmp_path / "run", f"--controller=python:{path}:Boom")
    contract = run_json(inhand, "contract", "--json")
    assert result.returncode == contract["exit_codes"]["internal"], result.stderr
    error = result.stderr.strip().splitlines()[-1]
    assert re.search(r"Boom\.step raised ZeroDivisionError: no torque left at cycle 99", error), error
    assert error.startswith("inhand: error: python controller"), error
    traceback = (tmp_path / "run" / "controller-traceback.txt").read_text()
    assert "Traceback" in traceback and "no torque left" in traceback and "user_controller.py" in traceback
    # The log is kept up to the failure.
    log = read_log(tmp_path / "run" / "episode.log")
    assert 90 <= len(log.sensed) < 3000
    s = summary(tmp_path / "run")
    assert s["cycles"] >= 90
    # The summary names what ended the run: a component that failed, not a peer gone quiet.
    assert (s["success"], s["failure"]) == (False, "component_died"), s


def test_a_step_that_returns_no_17_targets_is_named_by_what_it_returned(inhand, tmp_path):
    contract = run_json(inhand, "contract", "--json")
    for name, returned, words in [
        ("Short", "np.zeros(16)", "returned 16 values at cycle 0"),
        ("Long", "[0.0] * 18", "returned 18 values at cycle 0"),
        ("Text", "'ready'", "returned a str at cycle 0"),
    ]:
        path = write_controller(tmp_path, f"""
class {name}:
    def reset(self, episode):
        pass

    def step(self, sensed):
        return {returned}
""", name=f"returns_{name.lower()}.py")
        result = run(inhand, tmp_path / name, f"--controller=python:{path}:{name}")
        assert result.returncode == contract["exit_codes"]["internal"], result.stderr
        error = result.stderr.strip().splitlines()[-1]
        assert f"{name}.step {words}: not 17 joint targets" in error, error
        assert "array(" not in error, error


def test_kill_9_of_the_python_controller_is_named_within_2_s(inhand, tmp_path):
    path = write_controller(tmp_path, """
import time

class Slow:
    def reset(self, episode):
        pass

    def step(self, sensed):
        time.sleep(0.002)
        return np.array(sensed.joint_angles_rad)
""")
    launcher = subprocess.Popen([inhand, "run", f"--out={tmp_path / 'run'}", f"--controller=python:{path}:Slow"],
                                stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 30
    pid = None
    while pid is None and time.monotonic() < deadline:
        found = subprocess.run(["pgrep", "-f", "-P", str(launcher.pid), "inhand.controller"],
                               capture_output=True, text=True).stdout.split()
        pid = int(found[0]) if found else None
        time.sleep(0.05)
    assert pid is not None, "the Python controller process never started"
    # Let the episode get going, then kill the controller.
    time.sleep(1.5)
    os.kill(pid, signal.SIGKILL)
    killed = time.monotonic()
    _, stderr = launcher.communicate(timeout=30)
    named_after = time.monotonic() - killed
    assert launcher.returncode != 0
    last = stderr.strip().splitlines()[-1]
    assert "python controller" in last and "Slow" in last and "SIGKILL" in last, last
    assert named_after < 2.0, f"named after {named_after:.2f} s"
    assert (tmp_path / "run" / "episode.log").is_file()


def test_targets_out_of_the_limits_are_refused_by_the_simulator_and_counted(inhand, tmp_path):
    path = write_controller(tmp_path, """
class Rogue:
    def reset(self, episode):
        self.low, self.high = episode.joint_limits_rad.T

    def step(self, sensed):
        # Measured angles can be a hair outside the limits: clipped, they are sound targets.
        targets = np.clip(sensed.joint_angles_rad, self.low, self.high)
        if sensed.seq % 10 == 0:
            targets[3] = np.nan
        elif sensed.seq % 10 == 5:
            targets[7] = self.high[7] + 1.0
        return targets
""")
    result = run(inhand, tmp_path / "run", f"--controller=python:{path}:Rogue")
    assert result.returncode == 0, result.stderr
    refused = summary(tmp_path / "run")["rejected"]["simulator_commands"]
    assert (refused["non_finite"], refused["out_of_range"]) == (300, 300), refused


def test_a_missing_module_class_or_method_is_bad_input(inhand, tmp_path):
    contract = run_json(inhand, "contract", "--json")
    path = write_controller(tmp_path, "class NoStep:\n    def reset(self, episode):\n        pass\n")
    for controller, words in [
        ("python:no_such_module_anywhere:X", "cannot import no_such_module_anywhere"),
        (f"python:{path}:Missing", "has no class Missing"),
        (f"python:{path}:NoStep", "has no step method"),
    ]:
        result = run(inhand, tmp_path / "run", f"--controller={controller}", "--startup-timeout-ms=5000")
        # Bad input, as docs/python.md says: the run exits as the controller did.
        assert result.returncode == contract["exit_codes"]["bad_input"], (controller, result.stderr)
        assert words in result.stderr, result.stderr
        assert f"exit status: {contract['exit_codes']['bad_input']}" in result.stderr, result.stderr
    result = run(inhand, tmp_path / "run", "--controller=python:missing.py:X")
    assert result.returncode == contract["exit_codes"]["bad_input"] and "no such file" in result.stderr


def test_the_controller_is_blind_to_the_object(inhand, tmp_path):
    """What `reset` gets is the same whatever the object: swap it and nothing changes."""
    seen = []
    for obj in ("sphere", "box", "cylinder"):
        brief = run_json(inhand, "episode", f"--object={obj}", "--motion=rotate-y")
        seen.append(json.dumps(brief, sort_keys=True))
        assert "object" not in brief and "initial_joint_angles_rad" not in brief
    assert seen[0] == seen[1] == seen[2]
    brief = json.loads(seen[0])
    episode = inhand_package.Episode.from_brief(brief, run_id="r", seed=1)
    assert episode.joint_limits_rad.shape == (17, 2) and len(episode.displacement_m) == 2000


def test_no_name_the_contract_carries_is_typed_in_the_controller_or_the_environment():
    """The controller process, the environment and their helpers read every protocol name
    (topics, components, flags, engines, frame types, phases, flags' and counts' names, exit
    statuses, the controller choices) from the contract."""
    c = json.loads(pathlib.Path(bridge_frames.__file__).with_name("contract.json").read_text())
    names = set(c["topics"]) | {x["name"] for x in c["components"]} | set(c["engines"]) | set(c["phases"])
    names |= set(c["command_flags"]) | set(c["state_flags"]) | set(c["rejection_keys"]) | set(c["exit_codes"])
    names |= {o["flag"] for o in c["run_options"]} | {t["name"] for t in c["layout"]["types"]}
    names |= {c["python_controller_prefix"], c["external_controller"], c["service_name"], c["node_name"]}
    package = pathlib.Path(inhand_package.__file__).parent
    sources = sorted(package.glob("*.py"))
    assert {p.name for p in sources} >= {"controller.py", "env.py", "lockstep.py", "options.py"}
    for source in sources:
        literals = set(re.findall(r'"([^"\n]*)"', source.read_text())) | set(re.findall(r"'([^'\n]*)'", source.read_text()))
        typed = literals & names
        assert not typed, f"{source.name} types {sorted(typed)}: read them from the contract"


@pytest.mark.parametrize("fault", ["nan-state", "foreign-state", "repeat-state"])
def test_corrupt_foreign_and_repeated_states_are_counted_as_inhands_controller_counts_them(inhand, tmp_path, fault):
    counts = {}
    for controller in ("inhand", HOLD):
        out = tmp_path / controller.split(":")[0]
        result = run(inhand, out, f"--controller={controller}", f"--inject-fault={fault}", "--inject-every=50")
        assert result.returncode == 0, result.stderr
        s = summary(out)
        counts[controller] = (s["rejected"]["controller_inputs"], s["rejected"]["held_commands"])
    assert counts["inhand"] == counts[HOLD], counts
    assert sum(counts[HOLD][0].values()) + counts[HOLD][1] > 0, "the fault was injected and seen"


def test_a_dead_simulator_is_named_by_the_python_controller(inhand, tmp_path):
    # The launcher logs each component's last words at level info. A 30 s hold keeps the episode
    # running past the kill however fast the machine is (a default episode can end within 1 s).
    long = tmp_path / "long.toml"
    long.write_text("[timing]\nhold_s = 30.0\n")
    launcher = subprocess.Popen([inhand, "run", f"--out={tmp_path / 'run'}", f"--controller={HOLD}", f"--config={long}"],
                                stderr=subprocess.PIPE, text=True, env={**os.environ, "RUST_LOG": "info"})
    deadline, sim = time.monotonic() + 30, None
    while sim is None and time.monotonic() < deadline:
        found = subprocess.run(["pgrep", "-P", str(launcher.pid), "-f", "inhand-sim-rapier"], capture_output=True,
                               text=True).stdout.split()
        sim = int(found[0]) if found else None
        time.sleep(0.05)
    assert sim is not None
    time.sleep(1.0)
    os.kill(sim, signal.SIGKILL)
    _, stderr = launcher.communicate(timeout=30)
    contract = run_json(inhand, "contract", "--json")
    assert "inhand-sim-rapier failed (signal: 9 (SIGKILL))" in stderr.strip().splitlines()[-1], stderr
    # The Python controller saw the simulator's node dead, named it, and exited as a peer's death says.
    words = [line for line in stderr.splitlines() if "python controller" in line and "error" in line]
    assert any("inhand-sim-rapier died" in line for line in words), stderr
    assert contract["exit_codes"]["peer_died"] == 3
