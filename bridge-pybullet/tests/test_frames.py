"""The ctypes mirrors match the Rust frames byte for byte, as `inhand layout --json` describes
them; a changed layout is reported naming both sides."""

import copy
import ctypes

from bridge_pybullet import frames


def test_every_mirror_matches_inhands_layout(layout):
    assert frames.check_layout(layout) == []
    theirs = {t["name"]: t for t in layout["types"]}
    for mirror in frames.MIRRORS:
        rust = theirs[mirror.__name__]
        assert ctypes.sizeof(mirror) == rust["size"]
        assert ctypes.alignment(mirror) == rust["align"]
        assert mirror.type_name() == rust["type_name"]
        for (name, _), field in zip(mirror._fields_, rust["fields"]):
            assert name == field["name"]
            assert getattr(mirror, name).offset == field["offset"], f"{mirror.__name__}.{name}"
            assert getattr(mirror, name).size == field["size"]
        assert [f["type"] for f in frames.describe(mirror)["fields"]] == [f["type"] for f in rust["fields"]]


def test_the_protocol_versions_agree(layout):
    assert layout["frame_version"] == frames.FRAME_VERSION
    assert layout["iceoryx2_version"] == "0.10.0"


def test_a_changed_layout_is_named_with_both_sides(layout):
    moved = copy.deepcopy(layout)
    sim = next(t for t in moved["types"] if t["name"] == "SimState")
    sim["size"] = 392
    sim["fields"][1]["offset"] = 40
    problems = frames.check_layout(moved)
    assert any("SimState.size: bridge 416, inhand 392" in p for p in problems), problems
    assert any(p.startswith("SimState fields") for p in problems)

    older = copy.deepcopy(layout)
    older["frame_version"] = 1
    assert any("bridge speaks v4, inhand speaks v1" in p for p in frames.check_layout(older))


def test_a_frame_type_missing_on_either_side_is_reported(layout):
    fewer = copy.deepcopy(layout)
    fewer["types"] = [t for t in fewer["types"] if t["name"] != "GroundTruth"]
    assert any("GroundTruth: inhand has no such frame type" in p for p in frames.check_layout(fewer))
    more = copy.deepcopy(layout)
    more["types"].append({"name": "Extra", "type_name": "inhand.Extra.v4", "size": 8, "align": 8, "fields": []})
    assert any("Extra: the bridge has no mirror" in p for p in frames.check_layout(more))
