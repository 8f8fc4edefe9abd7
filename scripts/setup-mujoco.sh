#!/usr/bin/env bash
# Sets MuJoCo 3.17.0 up for the Rust MuJoCo simulator (services/sim-mujoco, `--sim mujoco`): the
# library of the package registry's `mujoco==3.17.0` wheel (the very wheel the Python bridge pins,
# so both MuJoCo hosts run one library) into .mujoco/lib, under the plain name libmujoco.so that
# the mujoco-rs crate links. Needs python3 with venv (for pip). Idempotent.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
version=3.17.0
lib="$root/.mujoco/lib"
if [[ ! -f "$lib/libmujoco.so.$version" ]]; then
    work="$root/.mujoco/download"
    rm -rf "$work"
    mkdir -p "$work" "$lib"
    "${PYTHON:-python3}" -m venv "$work/venv"
    "$work/venv/bin/python" -m pip download --quiet --disable-pip-version-check --no-deps \
        --only-binary=:all: "mujoco==$version" -d "$work"
    "$work/venv/bin/python" - "$work" "$lib" "$version" <<'PY'
import pathlib, sys, zipfile
work, lib, version = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2]), sys.argv[3]
(wheel,) = work.glob(f"mujoco-{version}-*.whl")
with zipfile.ZipFile(wheel) as z:
    (lib / f"libmujoco.so.{version}.part").write_bytes(z.read(f"mujoco/libmujoco.so.{version}"))
(lib / f"libmujoco.so.{version}.part").rename(lib / f"libmujoco.so.{version}")
PY
    rm -rf "$work"
fi
ln -sf "libmujoco.so.$version" "$lib/libmujoco.so"
echo "MuJoCo $version ready in .mujoco/lib; build the Rust MuJoCo simulator with:"
echo "  cargo build --release --workspace --features inhand-sim-mujoco/mujoco"
