#!/usr/bin/env bash
# Sets up the Python bridge's environment, bridge-pybullet/.venv, with the pinned
# requirements (pybullet, mujoco-core, the iceoryx2 wheel of the Rust crate's version, numpy, pytest, the
# mcap reader) and the bridge itself installed in it (`python -m bridge_pybullet` then works from anywhere).
# Idempotent: it does nothing when the environment matches requirements.txt already.
set -euo pipefail
cd "$(dirname "$0")/../bridge-pybullet"
python="${PYTHON:-python3}"
stamp=.venv/requirements.installed
if [[ -x .venv/bin/python ]] && cmp -s requirements.txt "$stamp" 2>/dev/null; then
    exit 0
fi
rm -rf .venv
"$python" -m venv .venv
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r requirements.txt
# The package itself, in place (what an editable install amounts to): a .pth file naming it.
site=$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
pwd > "$site/bridge_pybullet.pth"
cp requirements.txt "$stamp"
(cd / && "$OLDPWD/.venv/bin/python" -c 'import bridge_pybullet.frames, pybullet, mujoco, iceoryx2' >/dev/null)
echo "bridge-pybullet/.venv ready"
