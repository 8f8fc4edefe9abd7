"""Every name and number the bridge uses is the Rust definitions' own, as `inhand contract
--json` prints them: a rename on either side fails here."""

import os
import subprocess
import sys

from bridge_pybullet import __main__ as cli
from bridge_pybullet import engines, frames, transport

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


def test_names_of_the_domain_streams_nodes_and_events(inhand):
    c = contract(inhand)
    assert c["domain_prefix"] == transport.PREFIX_PATTERN
    assert c["root_path"] == transport.ROOT_PATH_PATTERN
    config = transport.inhand_config().global_cfg
    assert f'"{transport.ROOT_PATH_PATTERN.format(uid=os.geteuid())}"' in str(config.root_path)
    assert set(transport.TOPICS) <= set(c["topics"])
    for name in ("SIM_STATE", "GROUND_TRUTH", "SENSED_STATE", "COMMAND", "RECORDER_ACK", "SIMULATOR_REJECTIONS"):
        assert getattr(transport, name) in c["topics"], name
    run, topic, component = "RUN", "TOPIC", "noise"
    assert transport.service_name(run, topic) == c["service_name"].format(run_id=run, topic=topic)
    assert transport.node_name(component, run) == c["node_name"].format(component=component, run_id=run)
    assert transport.wake_topic(component) == c["wake_topic"].format(component=component)
    simulator = next(x for x in c["components"] if x["name"] == "simulator")
    assert simulator["rejections_topic"] == transport.SIMULATOR_REJECTIONS


def test_service_attributes_and_dead_peer_checks(inhand):
    c = contract(inhand)
    assert c["service"] == {
        "max_publishers": transport.MAX_PUBLISHERS,
        "max_subscribers": transport.MAX_SUBSCRIBERS,
        "subscriber_buffer": transport.SUBSCRIBER_BUFFER,
        "history_size": transport.HISTORY_SIZE,
    }
    assert c["dead_peer_check_ms"] == round(transport.DEAD_PEER_CHECK_S * 1000)
    assert (c["recorder_batch"], c["recorder_lag"]) == (transport.RECORDER_BATCH, transport.RECORDER_LAG)
    assert c["core_env"] == transport.CORE_ENV
    assert c["event_id_max_value"] == transport.EVENT_ID_MAX_VALUE


def test_process_names_rejection_keys_and_exit_codes(inhand):
    c = contract(inhand)
    assert tuple(x["name"] for x in c["components"]) == transport.COMPONENTS
    assert set(engines.ENGINES) < set(c["engines"])
    for component in c["components"]:
        for engine in engines.ENGINES:
            expected = engines.SIMULATORS[engine] if component["name"] == "simulator" else transport.BINARIES[component["name"]]
            assert component["process"][engine] == expected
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
    # Every name above is derived from this file; it must be what the binary in use prints.
    assert transport.CONTRACT == contract(inhand)


def test_no_topic_is_typed_in_the_bridges_code():
    import pathlib
    import re

    topics = set(transport.CONTRACT["topics"])
    for source in pathlib.Path(transport.__file__).parent.glob("*.py"):
        typed = set(re.findall(r'"([a-z_/]+)"', source.read_text())) & topics
        assert not typed, f"{source.name} types {sorted(typed)}: read them from transport.STREAMS"
