"""The sensed state as numpy sees it: views of the `SimState` frame, in place.

A `Sensed` handed to a controller's `step` reads the frame where the controller link holds it (its
arrays are views, not copies); it is valid during that call only: copy what you keep."""

import ctypes

import numpy as np

from bridge_pybullet import frames

SIM_STATE_DTYPE = np.dtype(frames.SimState)
PHASE_NAMES = {number: name for name, number in frames.PHASES.items()}


def state_view(address):
    """The `SimState` at `address` as a numpy record, without copying."""
    buffer = (ctypes.c_char * SIM_STATE_DTYPE.itemsize).from_address(address)
    return np.frombuffer(buffer, dtype=SIM_STATE_DTYPE, count=1)[0]


class Sensed:
    """One sensed state: what the fingertips and the pose estimate report, and when.

    Units: metres, radians, newtons, seconds; locations and the pose in the palm's frame;
    fingers in the order thumb, first, middle, ring; quaternions x, y, z, w."""

    __slots__ = ("_raw",)

    def __init__(self, raw):
        self._raw = raw

    @classmethod
    def at(cls, address):
        return cls(state_view(address))

    @property
    def raw(self):
        """The whole frame as a numpy record (field names as the Rust struct's)."""
        return self._raw

    @property
    def seq(self):
        return int(self._raw["header"]["seq"])

    @property
    def time_s(self):
        return int(self._raw["header"]["sim_time_ns"]) * 1e-9

    @property
    def phase(self):
        """grasp, stabilise, manipulate or done."""
        return PHASE_NAMES.get(int(self._raw["header"]["phase"]), "unknown")

    @property
    def joint_angles_rad(self):
        return self._raw["joint_angles_rad"]

    @property
    def tip_locations_palm_m(self):
        """(4, 3): each fingertip's contact location."""
        return self._raw["fingertips"]["location_palm_m"]

    @property
    def tip_forces_n(self):
        """(4,): each fingertip's contact force magnitude."""
        return self._raw["fingertips"]["force_n"]

    @property
    def tip_in_contact(self):
        """(4,) bool."""
        return self._raw["fingertips"]["in_contact"] != 0

    @property
    def tip_valid(self):
        """(4,) bool: False where the sensor dropped the reading (the state's flags)."""
        flags = int(self._raw["header"]["flags"])
        return np.array([not flags & frames.state_flag_tip_invalid(i) for i in range(frames.FINGERS)])

    @property
    def object_position_palm_m(self):
        return self._raw["object_pose_palm"]["position_m"]

    @property
    def object_orientation_xyzw(self):
        return self._raw["object_pose_palm"]["orientation_xyzw"]

    @property
    def pose_valid(self):
        return not int(self._raw["header"]["flags"]) & frames.STATE_FLAG_POSE_INVALID

    @property
    def tactile_time_s(self):
        """When the fingertips were read (earlier than `time_s` with a sensor's latency)."""
        return int(self._raw["tactile_time_ns"]) * 1e-9

    @property
    def pose_time_s(self):
        return int(self._raw["pose_time_ns"]) * 1e-9
