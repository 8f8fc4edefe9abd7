"""What a real episode leaves, read by tools that are not inhand's: the episode log through
the Python reader, and the MCAP recording through the `mcap` package, every message decoded
with its schema (protobuf from the file's descriptors, JSON). The two are checked against each
other: the log is what the Rust reader exported, so a pose in both is the same number."""

import json
import subprocess

import numpy as np
import pytest
from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory

from bridge_pybullet import frames
from bridge_pybullet.log import LogError, read_log


class JsonDecoderFactory(McapDecoderFactory):
    def decoder_for(self, message_encoding, schema):
        return json.loads if message_encoding == "json" else None


@pytest.fixture(scope="module")
def episode(inhand, tmp_path_factory):
    out = tmp_path_factory.mktemp("recorded")
    result = subprocess.run(
        [inhand, "run", "--mcap", "--out", str(out), "--json", "--peer-timeout-ms", "20000"],
        check=True,
        capture_output=True,
        text=True,
    )
    return out, json.loads(result.stdout.strip().splitlines()[-1])


def test_the_log_reads_into_arrays_cycle_by_cycle(episode):
    out, summary = episode
    log = read_log(out / "episode.log")
    assert not log.truncated
    assert log.header["motion"] == summary["motion"] == "translate-y"
    assert len(log) == summary["cycles"] + 1, "one record per cycle and the last state"
    assert np.array_equal(log.truth["header"]["seq"], np.arange(len(log)))
    assert np.array_equal(log.sensed["header"]["seq"], np.arange(len(log)))
    assert log.phase[0] == frames.PHASE_GRASP and log.phase[-1] == frames.PHASE_DONE
    assert log.has_command[:-1].all() and not log.has_command[-1]
    assert np.array_equal(log.command["header"]["seq"][:-1], np.arange(len(log) - 1))
    assert set(np.unique(log.phase)) == {1, 2, 3, 4}
    positions = log.truth["object_pose_world"]["position_m"]
    assert positions.shape == (len(log), 3) and np.isfinite(positions).all()
    # The grip the controller plans: the adaptive grip's 1.5 N margin through the release,
    # relaxing towards the configured 1 N once the object has been held without slip.
    grip = log.command["planned_force_n"][log.phase == frames.PHASE_MANIPULATE].mean(axis=1)
    assert ((grip > 0.95) & (grip < 1.55)).all()
    assert grip[-1] < grip[0] - 0.1


def test_a_cut_log_reads_as_truncated_and_a_foreign_file_is_refused(episode, tmp_path):
    out, _ = episode
    data = (out / "episode.log").read_bytes()
    cut = tmp_path / "cut.log"
    cut.write_bytes(data[: len(data) // 2])
    log = read_log(cut)
    assert log.truncated and 0 < len(log) < 3001
    assert np.array_equal(log.truth["header"]["seq"], np.arange(len(log)))
    (tmp_path / "other.log").write_bytes(b"not a log at all")
    with pytest.raises(LogError, match="not an inhand episode log"):
        read_log(tmp_path / "other.log")
    (tmp_path / "old.log").write_bytes(b"INHNDLOG" + (3).to_bytes(4, "little"))
    with pytest.raises(LogError, match="version 3"):
        read_log(tmp_path / "old.log")


def test_the_mcap_recording_decodes_fully_with_its_schemas(episode):
    out, summary = episode
    log = read_log(out / "episode.log")
    cycles = len(log)
    counts, times, tf_at = {}, {}, {}
    with open(out / "episode.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[ProtobufDecoderFactory(), JsonDecoderFactory()])
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        attachments = {a.name: a.data for a in reader.iter_attachments()}
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            assert decoded is not None, channel.topic
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            times.setdefault(channel.topic, []).append(message.log_time)
            if channel.topic == "/tf" and len(tf_at) < 2000:
                tf_at[message.log_time] = decoded
            if channel.topic == "/summary":
                assert decoded["success"] == summary["success"]
            if channel.topic == "/scene/hand":
                links = {e.frame_id for e in decoded.entities}
                assert {"palm", "thdistal", "ffdistal", "mfdistal", "rfdistal"} <= links
    per_cycle = ["/tf", "/scene/object", "/scene/contacts", "/joints", "/forces", "/phase"]
    assert counts == {**{t: cycles for t in per_cycle}, "/scene/hand": 1, "/summary": 1}
    sim_ns = log.truth["header"]["sim_time_ns"]
    for topic in per_cycle:
        assert np.array_equal(np.array(times[topic], dtype=np.uint64), sim_ns), f"{topic}: simulated time"
    assert metadata["episode"]["motion"] == "translate-y" and "summary" in metadata
    assert attachments["shadow_hand_4f.urdf"].startswith(b"<?xml")
    # One known pose: the true object pose of cycle 1000 in /tf is the log's, to the bit.
    k = 1000
    transforms = {t.child_frame_id: t for t in tf_at[int(sim_ns[k])].transforms}
    obj = transforms["object"]
    assert obj.parent_frame_id == "world"
    expected = log.truth["object_pose_world"][k]
    got = [obj.translation.x, obj.translation.y, obj.translation.z]
    assert got == list(expected["position_m"])
    rotation = [obj.rotation.x, obj.rotation.y, obj.rotation.z, obj.rotation.w]
    assert np.allclose(rotation, expected["orientation_xyzw"], atol=1e-15) or np.allclose(
        rotation, -expected["orientation_xyzw"], atol=1e-15
    )
    # Every link of the hand has its transform, chained from the palm.
    assert len(transforms) == 1 + 17 + 2, "world->palm, 17 joints, object, object_sensed"
