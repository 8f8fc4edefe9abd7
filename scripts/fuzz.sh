#!/usr/bin/env bash
# The fuzz targets at full size: 1 000 000 generated frames per component (corrupt, repeated,
# another run's, out of order, NaN) through the in-memory driver of each role, every answer
# checked against its oracle. Prints each target's figure. Usage: bash scripts/fuzz.sh [FRAMES]
set -euo pipefail
cd "$(dirname "$0")/.."
INHAND_FUZZ_FRAMES="${1:-1000000}" cargo test --release -p inhand-tests --test fuzz -- --nocapture --test-threads 2 2>&1 \
  | grep --line-buffered -E "frames in|commands in|test result|panicked|FAILED"
# The simulator's target on MuJoCo in Rust too, once MuJoCo is set up (scripts/setup-mujoco.sh).
if [[ -e .mujoco/lib/libmujoco.so ]]; then
    INHAND_FUZZ_FRAMES="${1:-1000000}" cargo test --release -p inhand-sim-mujoco --features mujoco --test fuzz -- --nocapture 2>&1 \
      | grep --line-buffered -E "commands in|test result|panicked|FAILED"
fi
