#!/usr/bin/env bash
# Puts `inhand` on the PATH: `cargo install` of the command line and of every component binary
# (the simulators, the noise injector, the controller, the recorder) into `~/.cargo/bin` (or
# `$CARGO_INSTALL_ROOT/bin`), side by side, as the launcher wants them. With MuJoCo set up
# (`bash scripts/setup-mujoco.sh`), the Rust MuJoCo simulator is built with it. The checkout's
# `target/` is shared, so what is built already is not built again.
set -euo pipefail
cd "$(dirname "$0")/.."
packages=(services/cli sim-rapier services/noise services/controller/process services/recorder)
for package in "${packages[@]}"; do
    cargo install --locked --quiet --force --target-dir target --path "$package"
done
if [[ -e .mujoco/lib/libmujoco.so ]]; then
    cargo install --locked --quiet --force --target-dir target --path services/sim-mujoco --features mujoco
else
    cargo install --locked --quiet --force --target-dir target --path services/sim-mujoco
fi
echo "installed: $(command -v inhand || echo "inhand, in ${CARGO_INSTALL_ROOT:-$HOME/.cargo}/bin (not on your PATH)")"
