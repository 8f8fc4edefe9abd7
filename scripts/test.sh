#!/usr/bin/env bash
# The one test command: builds everything, sets up the PyBullet bridge's Python environment
# (idempotent: skipped when it is current), and runs every test of the workspace and the
# bridge's pytest suite. It installs what it needs itself, so it works on a fresh clone.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --workspace --bins
bash scripts/setup-bridge.sh
cargo test --workspace --all-targets
INHAND_BIN="$PWD/target/debug/inhand" bridge-pybullet/.venv/bin/python -m pytest -q bridge-pybullet/tests
