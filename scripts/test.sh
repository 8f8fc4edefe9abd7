#!/usr/bin/env bash
# The one test command: sets MuJoCo up, builds everything in the release profile (the main job's, so a new
# user compiles the workspace once) with the Rust MuJoCo simulator, sets up the PyBullet bridge's Python environment
# and the Ray driver's (both idempotent: skipped when current), and runs every test of the workspace and the
# bridge's pytest suite. It installs what it needs itself, so it works on a fresh clone.
set -euo pipefail
cd "$(dirname "$0")/.."
# MuJoCo's library first, so that the Rust MuJoCo simulator builds with it (and every cargo
# command below passes the same feature: one without it would rebuild that binary without MuJoCo).
bash scripts/setup-mujoco.sh
features=(--features inhand-sim-mujoco/mujoco)
cargo build --release --workspace --bins "${features[@]}"
bash scripts/setup-bridge.sh
bash scripts/setup-ray.sh
# Both environments are made: a test that needs one fails without it (a bare `cargo test`
# skips it, saying how to make it).
export INHAND_REQUIRE_ENVS=1
cargo test --release --workspace --all-targets "${features[@]}"
INHAND_BIN="$PWD/target/release/inhand" bridge-pybullet/.venv/bin/python -m pytest -q bridge-pybullet/tests
