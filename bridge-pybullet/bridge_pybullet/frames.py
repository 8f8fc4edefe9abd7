"""ctypes mirrors of the frames in `shared/frames/src/lib.rs`, byte for byte.

The Rust structs are `#[repr(C)]` with explicit padding, so ctypes' natural alignment gives
the same layout. `check_layout` compares these mirrors with what `inhand layout --json`
prints (pytest does, and the bridge at start-up); iceoryx2 compares the type names and sizes
when a service is opened.
"""

import ctypes

FRAME_VERSION = 4
FINGERS = 4
JOINTS = 17

PHASE_GRASP, PHASE_STABILISE, PHASE_MANIPULATE, PHASE_DONE = 1, 2, 3, 4
PHASES = {"grasp": PHASE_GRASP, "stabilise": PHASE_STABILISE, "manipulate": PHASE_MANIPULATE, "done": PHASE_DONE}

f64, u32, u64 = ctypes.c_double, ctypes.c_uint32, ctypes.c_uint64


def _versioned(name):
    @staticmethod
    def type_name():
        return f"inhand.{name}.v{FRAME_VERSION}"

    return type_name


class FrameHeader(ctypes.Structure):
    _fields_ = [
        ("seq", u64),
        ("sim_time_ns", u64),
        ("send_time_ns", u64),
        ("recv_time_ns", u64),
        ("run_tag", u64),
        ("phase", u32),
        ("flags", u32),
    ]
    type_name = _versioned("FrameHeader")


class Pose(ctypes.Structure):
    _fields_ = [("position_m", f64 * 3), ("orientation_xyzw", f64 * 4)]
    type_name = _versioned("Pose")


class FingertipContact(ctypes.Structure):
    _fields_ = [("location_palm_m", f64 * 3), ("force_n", f64), ("in_contact", u32), ("_reserved", u32)]
    type_name = _versioned("FingertipContact")


class TrueContact(ctypes.Structure):
    _fields_ = [
        ("point_world_m", f64 * 3),
        ("normal_world", f64 * 3),
        ("normal_object", f64 * 3),
        ("force_n", f64),
        ("in_contact", u32),
        ("_reserved", u32),
    ]
    type_name = _versioned("TrueContact")


class SimState(ctypes.Structure):
    _fields_ = [
        ("header", FrameHeader),
        ("joint_angles_rad", f64 * JOINTS),
        ("fingertips", FingertipContact * FINGERS),
        ("object_pose_palm", Pose),
        # When the fingertips and the pose were sampled (simulation time): the state's own
        # time from a simulator, earlier once the noise injector models the sensors' timing.
        ("tactile_time_ns", u64),
        ("pose_time_ns", u64),
    ]
    type_name = _versioned("SimState")


def state_flag_tip_invalid(finger):
    """A sensed state's header flag: fingertip `finger`'s reading is invalid (a dropout)."""
    return 1 << finger


STATE_FLAG_POSE_INVALID = 1 << FINGERS

# A command's header flag: the command holds the last targets (its state was not acted on).
COMMAND_FLAG_HELD = 1 << 2


class GroundTruth(ctypes.Structure):
    _fields_ = [
        ("header", FrameHeader),
        ("object_pose_world", Pose),
        ("object_linear_velocity_m_s", f64 * 3),
        ("object_angular_velocity_rad_s", f64 * 3),
        ("contacts", TrueContact * FINGERS),
        ("finger_collisions", u32),
        ("non_tip_object_contacts", u32),
        ("object_fixed", u32),
        ("late_commands", u32),
        ("deadline_misses", u32),
        ("stale_steps", u32),
        ("step_lateness_ns", u64),
    ]
    type_name = _versioned("GroundTruth")


class JointCommand(ctypes.Structure):
    _fields_ = [
        ("header", FrameHeader),
        ("target_joint_angles_rad", f64 * JOINTS),
        ("reference_pose_palm", Pose),
        ("planned_force_n", f64 * FINGERS),
    ]
    type_name = _versioned("JointCommand")


class RejectionReport(ctypes.Structure):
    """A component's rejection counts, sent once to the recorder at the episode's end."""

    _fields_ = [
        ("header", FrameHeader),
        ("other_run", u64),
        ("repeats", u64),
        ("non_finite", u64),
        ("out_of_range", u64),
        ("gaps", u64),
    ]
    type_name = _versioned("RejectionReport")


REJECTION_KEYS = ("other_run", "repeats", "non_finite", "out_of_range", "gaps")

MIRRORS = [FrameHeader, Pose, FingertipContact, TrueContact, SimState, GroundTruth, JointCommand, RejectionReport]


def rust_type_name(ctype):
    """The Rust spelling of a field's type, as `inhand layout --json` writes it."""
    if issubclass(ctype, ctypes.Array):
        return f"[{rust_type_name(ctype._type_)}; {ctype._length_}]"
    if issubclass(ctype, ctypes.Structure):
        return ctype.__name__
    return {ctypes.c_double: "f64", ctypes.c_uint32: "u32", ctypes.c_uint64: "u64"}[ctype]


def describe(mirror):
    """One mirror as `inhand layout --json` describes a type."""
    fields = []
    for name, ctype in mirror._fields_:
        descriptor = getattr(mirror, name)
        fields.append({"name": name, "offset": descriptor.offset, "size": descriptor.size, "type": rust_type_name(ctype)})
    return {
        "name": mirror.__name__,
        "type_name": mirror.type_name(),
        "size": ctypes.sizeof(mirror),
        "align": ctypes.alignment(mirror),
        "fields": fields,
    }


def check_layout(layout):
    """Differences between these mirrors and a protocol layout (`inhand layout --json`), one
    line each; empty when they agree on version, sizes, alignments and every field."""
    problems = []
    if layout.get("frame_version") != FRAME_VERSION:
        problems.append(f"frame version: the bridge speaks v{FRAME_VERSION}, inhand speaks v{layout.get('frame_version')}")
    theirs = {t["name"]: t for t in layout.get("types", [])}
    for mirror in MIRRORS:
        ours = describe(mirror)
        other = theirs.pop(ours["name"], None)
        if other is None:
            problems.append(f"{ours['name']}: inhand has no such frame type")
            continue
        for key in ("type_name", "size", "align"):
            if ours[key] != other[key]:
                problems.append(f"{ours['name']}.{key}: bridge {ours[key]!r}, inhand {other[key]!r}")
        ours_fields = [(f["name"], f["offset"], f["size"], f["type"]) for f in ours["fields"]]
        their_fields = [(f["name"], f["offset"], f["size"], f["type"]) for f in other["fields"]]
        if ours_fields != their_fields:
            problems.append(f"{ours['name']} fields: bridge {ours_fields}, inhand {their_fields}")
    for name in theirs:
        problems.append(f"{name}: the bridge has no mirror of this frame type")
    return problems
