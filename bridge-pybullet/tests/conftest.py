"""Shared fixtures: the inhand binary the mirrors are checked against, and scenarios from it."""

import json
import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


def inhand_binary():
    if os.environ.get("INHAND_BIN"):
        return os.environ["INHAND_BIN"]
    for profile in ("release", "debug"):
        candidate = REPO / "target" / profile / "inhand"
        if candidate.is_file():
            return str(candidate)
    raise RuntimeError("build the binaries first: cargo build --release --workspace --bins (scripts/test.sh does)")


@pytest.fixture(scope="session")
def inhand():
    return inhand_binary()


def run_json(inhand, *args):
    out = subprocess.run([inhand, *args], check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


@pytest.fixture(scope="session")
def layout(inhand):
    return run_json(inhand, "layout", "--json")


@pytest.fixture(scope="session")
def scenario_of(inhand):
    cache = {}

    def get(obj="cylinder", motion="translate-y", run_id=None, gravity="axis"):
        key = (obj, motion, run_id, gravity)
        if key not in cache:
            args = ["scene", "--object", obj, "--motion", motion, f"--gravity={gravity}"]
            if run_id:
                args += ["--run-id", run_id]
            cache[key] = run_json(inhand, *args)
        return cache[key]

    return get
