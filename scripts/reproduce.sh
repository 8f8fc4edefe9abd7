#!/usr/bin/env bash
# Reruns the figures of docs/results.md, each beside its documented value; the last line says
# `K of N figures as documented`. `--quick`: a documented subset (about 5 minutes on two cores).
# Builds the binaries first (with the Rust MuJoCo simulator: MuJoCo set up if it is not) and
# the bridge's environment (the three-engine figures run PyBullet).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-mujoco.sh
cargo build --release --workspace --bins --features inhand-sim-mujoco/mujoco
bash scripts/setup-bridge.sh
exec bridge-pybullet/.venv/bin/python scripts/reproduce.py "$@"
