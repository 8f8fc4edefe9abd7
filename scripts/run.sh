#!/usr/bin/env bash
# The main job: builds the inhand binaries (release) and runs `inhand run` with any arguments
# given, by default one rapier episode of the cylinder translated 0.5 cm along y.
#   bash scripts/run.sh --object sphere --motion rotate-y --pos-noise 0.005 --force-noise 0.3
set -euo pipefail
cd "$(dirname "$0")/.."
# With MuJoCo set up (scripts/setup-mujoco.sh), the Rust MuJoCo simulator is built with it.
features=()
[[ -e .mujoco/lib/libmujoco.so ]] && features=(--features inhand-sim-mujoco/mujoco)
cargo build --release --workspace --bins "${features[@]}"
exec target/release/inhand run "$@"
