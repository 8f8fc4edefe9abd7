"""Reader of inhand's episode logs (`RUN_DIR/episode.log`) into numpy arrays.

    from bridge_pybullet.log import read_log
    log = read_log("runs/cylinder-translate-y-1/episode.log")
    log.header["motion"]                                  # the JSON header, a dict
    log.truth["object_pose_world"]["position_m"]          # (N, 3) true object positions
    log.sensed["fingertips"]["force_n"]                   # (N, 4) what the controller sensed
    log.command["planned_force_n"][log.has_command]       # (M, 4) the planned forces
    log.sim_time_s, log.phase                             # (N,) each

The format: the magic `INHNDLOG`, a little-endian u32 version, then length-prefixed chunks
(u32 length, then the bytes): first the header as JSON, then one record per cycle. A record
is the cycle's frames field by field in their `#[repr(C)]` layout (`frames.py` mirrors it):
the ground truth, the true state, the sensed state, a one-byte tag, and the command when the
tag is 1 (the last cycle has none). A log cut short (a crash mid-write) reads as `truncated`
with every complete record before the cut.
"""

import ctypes
import dataclasses
import json
import pathlib
import struct

import numpy as np

from . import frames

LOG_MAGIC = b"INHNDLOG"
# The log format this reader reads: the contract's (beside this file, kept current by a Rust test).
LOG_VERSION = json.loads(pathlib.Path(__file__).with_name("contract.json").read_text())["log_version"]

TRUTH = np.dtype(frames.GroundTruth)
STATE = np.dtype(frames.SimState)
COMMAND = np.dtype(frames.JointCommand)
_OBSERVED = ctypes.sizeof(frames.GroundTruth) + 2 * ctypes.sizeof(frames.SimState)
_COMMAND = ctypes.sizeof(frames.JointCommand)


class LogError(Exception):
    """The file is not an episode log this reader understands (the message says why)."""


@dataclasses.dataclass
class EpisodeLog:
    header: dict
    truth: np.ndarray
    state: np.ndarray
    sensed: np.ndarray
    # Commands, one row per record; rows without a command (`~has_command`) are zeros.
    command: np.ndarray
    has_command: np.ndarray
    truncated: bool

    @property
    def sim_time_s(self):
        return self.state["header"]["sim_time_ns"] * 1e-9

    @property
    def phase(self):
        """Each record's phase: frames.PHASE_GRASP … PHASE_DONE."""
        return self.state["header"]["phase"]

    def __len__(self):
        return len(self.truth)


def read_log(path):
    data = open(path, "rb").read()
    if len(data) < 12 or data[:8] != LOG_MAGIC:
        raise LogError(f"{path} is not an inhand episode log")
    (version,) = struct.unpack_from("<I", data, 8)
    if version != LOG_VERSION:
        raise LogError(f"log {path} has version {version}; this reader reads version {LOG_VERSION}")
    chunks, truncated = _chunks(data, 12)
    if not chunks:
        raise LogError(f"{path} is not an inhand episode log (no header)")
    try:
        header = json.loads(chunks[0])
    except ValueError as e:
        raise LogError(f"{path}: the header is not JSON ({e})") from None
    observed, commands, has_command = [], [], []
    for chunk in chunks[1:]:
        if len(chunk) == _OBSERVED + 1 and chunk[_OBSERVED] == 0:
            commands.append(bytes(_COMMAND))
            has_command.append(False)
        elif len(chunk) == _OBSERVED + 1 + _COMMAND and chunk[_OBSERVED] == 1:
            commands.append(chunk[_OBSERVED + 1 :])
            has_command.append(True)
        else:
            truncated = True  # a record that does not decode ends the log, as in Rust
            break
        observed.append(chunk[:_OBSERVED])
    n = len(observed)
    rows = np.frombuffer(b"".join(observed), dtype=np.uint8).reshape(n, _OBSERVED)
    t, s = TRUTH.itemsize, STATE.itemsize
    split = lambda lo, hi, dtype: np.ascontiguousarray(rows[:, lo:hi]).view(dtype).reshape(n)
    return EpisodeLog(
        header=header,
        truth=split(0, t, TRUTH),
        state=split(t, t + s, STATE),
        sensed=split(t + s, t + 2 * s, STATE),
        command=np.frombuffer(b"".join(commands), dtype=COMMAND).reshape(n),
        has_command=np.array(has_command, dtype=bool),
        truncated=truncated,
    )


def _chunks(data, offset):
    """The complete length-prefixed chunks from `offset`, and whether the data ends inside one."""
    chunks = []
    while offset < len(data):
        if offset + 4 > len(data):
            return chunks, True
        (length,) = struct.unpack_from("<I", data, offset)
        if length > 1 << 20 or offset + 4 + length > len(data):
            return chunks, True
        chunks.append(data[offset + 4 : offset + 4 + length])
        offset += 4 + length
    return chunks, False
