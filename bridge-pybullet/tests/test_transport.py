"""The bridge's iceoryx2 side agrees with the Rust processes: the same run tag, and a stream
of another frame layout is refused with a message naming both."""

import ctypes
import os

import pytest

from bridge_pybullet import frames, transport


def unique_run(name):
    return f"py{os.getpid()}{name}"


def test_the_run_tag_is_the_rust_one(scenario_of):
    for run_id in ("abc", "r123x9f", unique_run("tag")):
        assert transport.run_tag(run_id) == scenario_of(run_id=run_id)["run_tag"]


def test_bad_run_ids_are_refused():
    for bad in ("", "a/b", "x" * 41, "dots.are.not.allowed"):
        with pytest.raises(transport.TransportError, match="run id"):
            transport.Node(bad)


class SimStateV1(ctypes.Structure):
    """The state frame of frame version 1 (392 bytes)."""

    _fields_ = [("words", ctypes.c_uint64 * 49)]

    @staticmethod
    def type_name():
        return "inhand.SimState.v1"


def test_a_stream_of_another_layout_is_refused_naming_both():
    run_id = unique_run("old")
    old = transport.Node(run_id, component="noise")
    old.pubsub(transport.SIM_STATE, SimStateV1).subscriber_builder().create()
    ours = transport.Node(run_id)
    try:
        with pytest.raises(transport.LayoutMismatch) as refused:
            ours.pubsub(transport.SIM_STATE, frames.SimState)
        message = str(refused.value)
        assert "inhand.SimState.v4 (416 bytes, align 8)" in message
        assert "inhand.SimState.v1 (392 bytes, align 8)" in message
    finally:
        ours.close()
        old.close()


def test_frames_cross_a_stream_intact_and_wake_their_consumer():
    run_id = unique_run("pubsub")
    node = transport.Node(run_id)
    try:
        wake = node.wake("noise")
        inbox = node.inbox(transport.SIM_STATE, frames.SimState)
        outbox = node.outbox(transport.SIM_STATE, frames.SimState, ["noise"])
        state = frames.SimState()
        state.header.seq, state.header.run_tag = 41, node.run_tag
        state.joint_angles_rad[16] = 1.25
        state.fingertips[3].force_n = 0.5
        outbox.send(state, wake=("noise",))
        assert wake.wait_until(1.0, lambda: True if inbox.subscriber.has_samples() else None)
        got = inbox.take()
        assert bytes(got) == bytes(state)
        assert inbox.take() is None
        # Nothing arrives: the wait gives up after its timeout instead of hanging.
        assert wake.wait_until(0.05, inbox.take) is None
    finally:
        node.close()
