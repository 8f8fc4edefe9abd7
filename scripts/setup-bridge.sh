#!/usr/bin/env bash
# Sets up the Python bridge's environment, bridge-pybullet/.venv, with the pinned
# requirements (pybullet, mujoco 3.17.0, the iceoryx2 wheel of the Rust crate's version, numpy, pytest, the
# mcap reader, maturin) and the bridge itself installed in it (`python -m bridge_pybullet` then works from
# anywhere), then builds inhand's controller as a Python module (`inhand_controller`, PyO3, with maturin)
# and installs it there. Idempotent: requirements.txt is installed again only when it changed (into the same
# environment: what a user added stays), and the
# module reinstalled only when its build changed. (`pip install ./bridge-pybullet` installs the
# same, the module built in, into any environment: see the README.)
set -euo pipefail
cd "$(dirname "$0")/../bridge-pybullet"
python="${PYTHON:-python3}"
stamp=.venv/requirements.installed
if ! { [[ -x .venv/bin/python ]] && cmp -s requirements.txt "$stamp" 2>/dev/null; }; then
    # Made once; a changed requirements.txt is installed into it, keeping what a user added.
    [[ -x .venv/bin/python ]] || "$python" -m venv .venv
    .venv/bin/python -m pip install --quiet --disable-pip-version-check -r requirements.txt
    # The package itself, in place (what an editable install amounts to): a .pth file naming it.
    site=$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
    pwd > "$site/bridge_pybullet.pth"
    cp requirements.txt "$stamp"
fi
# inhand's controller as a Python module: cargo rebuilds it when the controller changed.
wheels=controller-py/target/wheels
rm -rf "$wheels"
.venv/bin/maturin build --quiet --release --manifest-path controller-py/Cargo.toml --out "$wheels" >/dev/null
wheel=$(ls "$wheels"/inhand_controller-*.whl)
if ! sha256sum "$wheel" | cut -d' ' -f1 | cmp -s - .venv/controller.installed 2>/dev/null; then
    .venv/bin/python -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps "$wheel"
    sha256sum "$wheel" | cut -d' ' -f1 > .venv/controller.installed
fi
(cd / && "$OLDPWD/.venv/bin/python" -c 'import bridge_pybullet.frames, pybullet, mujoco, iceoryx2, inhand_controller' >/dev/null)
echo "bridge-pybullet/.venv ready"
