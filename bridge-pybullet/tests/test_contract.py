"""Every name and number the bridge uses is the Rust definitions' own, as `inhand contract
--json` prints them: a rename on either side fails here."""

import json
import pathlib
import subprocess
import sys

from bridge_pybullet import __main__ as cli
from bridge_pybullet import engines, frames

CONTRACT_FILE = pathlib.Path(frames.__file__).with_name("contract.json")

from conftest import run_json


def contract(inhand):
    return run_json(inhand, "contract", "--json")


def test_frames_phases_and_flags(inhand):
    c = contract(inhand)
    assert c["frame_version"] == frames.FRAME_VERSION
    assert frames.check_layout(c["layout"]) == []
    assert c["phases"] == frames.PHASES
    tips = [c["state_flags"][f"{f}_invalid"] for f in ("thumb", "first", "middle", "ring")]
    assert tips == [frames.state_flag_tip_invalid(i) for i in range(frames.FINGERS)]
    assert c["state_flags"]["pose_invalid"] == frames.STATE_FLAG_POSE_INVALID
    assert c["iceoryx2_version"] == __import__("importlib.metadata").metadata.version("iceoryx2")


def test_process_names_rejection_keys_and_exit_codes(inhand):
    c = contract(inhand)
    assert set(engines.ENGINES) < set(c["engines"])
    simulator = next(x for x in c["components"] if x["name"] == "simulator")
    for engine in engines.ENGINES:
        assert simulator["process"][engine] == engines.SIMULATORS[engine]
    assert tuple(c["rejection_keys"]) == frames.REJECTION_KEYS
    assert c["exit_codes"] == cli.EXIT_CODES


def test_the_bridge_takes_every_run_option_it_uses(inhand):
    c = contract(inhand)
    flags = {o["flag"] for o in c["run_options"]}
    assert set(cli.USED_OPTIONS) <= flags and set(cli.SCENE_OPTIONS) <= flags
    # Every option a launcher passes parses, in the launcher's `--flag=value` spelling.
    argv = [f"{o['flag']}={o['default']}" if o["takes_value"] else o["flag"]
            for o in c["run_options"] if o["default"] is not None or not o["takes_value"]]
    argv = [a for a in argv if a != "--realtime"]
    args = cli.parse(argv + ["--run-id=r1", "--sim=pybullet"], c)
    assert (args.run_id, args.peer_timeout_ms, args.object) == ("r1", 2000, "cylinder")
    help_text = subprocess.run([sys.executable, "-m", "bridge_pybullet", "--inhand", inhand, "--help"],
                               capture_output=True, text=True, check=True).stdout
    assert "--inject-every" in help_text


def test_the_packages_contract_file_is_the_binarys(inhand):
    # For tools outside that speak iceoryx2 themselves: what the binary in use prints.
    assert json.loads(CONTRACT_FILE.read_text()) == contract(inhand)


def test_no_topic_is_typed_in_the_bridges_code():
    import re

    topics = set(json.loads(CONTRACT_FILE.read_text())["topics"])
    for source in CONTRACT_FILE.parent.glob("*.py"):
        typed = set(re.findall(r'"([a-z_/]+)"', source.read_text())) & topics
        assert not typed, f"{source.name} types {sorted(typed)}: the Rust runtime names the streams"
