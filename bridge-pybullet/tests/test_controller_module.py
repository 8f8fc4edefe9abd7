"""inhand's controller as a Python module (`inhand_controller`, PyO3): fed a recorded episode's
sensed states, in order, it answers with the very commands the controller process sent —
targets, reference, planned forces and flags, bit for bit — on the README's default episode
and on a noisy figure eight. Only the transport's send and receive stamps are not its own."""

import json
import subprocess

import numpy as np
import pytest

import inhand_controller
from bridge_pybullet import frames
from bridge_pybullet.log import read_log

COMMAND = np.dtype(frames.JointCommand)
# What the process's own stamps are; everything else must be the module's to the bit.
STAMPS = {"send_time_ns", "recv_time_ns"}


def recorded(inhand, out, args):
    subprocess.run(
        [inhand, "run", *args, "--out", str(out), "--peer-timeout-ms", "20000"], check=True, capture_output=True
    )
    return read_log(out / "episode.log")


def without_stamps(command):
    header = {name: command["header"][name] for name in COMMAND["header"].names if name not in STAMPS}
    rest = {name: command[name] for name in COMMAND.names if name != "header"}
    return {k: np.asarray(v).tobytes() for k, v in {**header, **rest}.items()}


@pytest.mark.parametrize(
    "args",
    [
        [],
        ["--object", "box", "--motion", "figure-eight", "--pos-noise", "0.005", "--force-noise", "0.3", "--seed", "3"],
    ],
    ids=["default", "noisy-figure-eight"],
)
def test_the_module_gives_the_processs_commands_bit_for_bit(inhand, tmp_path, args):
    log = recorded(inhand, tmp_path, args)
    episode = log.header["episode"]
    controller = inhand_controller.Controller(episode["task"], json.dumps(episode["config"]))
    compared = 0
    for k in range(len(log.sensed)):
        answer = controller.step(log.sensed[k].tobytes())
        assert (answer is None) == (not log.has_command[k]), f"cycle {k}"
        if answer is None:
            continue
        mine = np.frombuffer(answer, dtype=COMMAND)[0]
        assert without_stamps(mine) == without_stamps(log.command[k]), f"cycle {k} differs"
        compared += 1
    assert compared == len(log.sensed) - 1 > 1000


def test_bad_input_is_a_clear_error():
    with pytest.raises(ValueError, match="task"):
        inhand_controller.Controller("jump")
    with pytest.raises(ValueError, match="preset"):
        inhand_controller.Controller("translate-y", preset="vortex")
    with pytest.raises(ValueError, match="unknown"):
        inhand_controller.Controller("translate-y", "[controller]\nno_such_key = 1\n")
    controller = inhand_controller.Controller("translate-y")
    with pytest.raises(ValueError, match="bytes"):
        controller.step(b"short")
    assert inhand_controller.SIM_STATE_SIZE == frames.ctypes.sizeof(frames.SimState)
    assert inhand_controller.JOINT_COMMAND_SIZE == COMMAND.itemsize
