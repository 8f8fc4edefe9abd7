#!/usr/bin/env bash
# The fuzz targets at full size: 1 000 000 generated frames per component (corrupt, repeated,
# another run's, out of order, NaN) through the in-memory driver of each role, and through the
# Python binding over processes, every answer checked against its oracle. Prints each target's figure. Usage: bash scripts/fuzz.sh [FRAMES]
set -euo pipefail
cd "$(dirname "$0")/.."
INHAND_FUZZ_FRAMES="${1:-1000000}" cargo test --release -p inhand-tests --test fuzz -- --nocapture --test-threads 2 2>&1 \
  | grep --line-buffered -E "frames in|commands in|test result|panicked|FAILED"
# The targets through the Python binding, over processes: the bridge's two engines as a source,
# a Python controller through the link (the bridge's environment: bash scripts/setup-bridge.sh).
INHAND_FUZZ_FRAMES="${1:-1000000}" INHAND_REQUIRE_ENVS=1 cargo test --release -p inhand-tests --test fuzz_python -- --nocapture --test-threads 2 2>&1 \
  | grep --line-buffered -E "frames in|commands in|test result|panicked|FAILED"
# The simulator's target on MuJoCo in Rust too, once MuJoCo is set up (scripts/setup-mujoco.sh).
if [[ -e .mujoco/lib/libmujoco.so ]]; then
    INHAND_FUZZ_FRAMES="${1:-1000000}" cargo test --release -p inhand-sim-mujoco --features mujoco --test fuzz -- --nocapture 2>&1 \
      | grep --line-buffered -E "commands in|test result|panicked|FAILED"
fi
