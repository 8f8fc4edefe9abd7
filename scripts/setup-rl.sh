#!/usr/bin/env bash
# Sets up the training example's Python environment, scripts/.venv-rl: the bridge's pinned
# requirements, the RL library of requirements-rl.txt (skrl on JAX, about 200 MB), the inhand
# package and inhand's controller module, for `scripts/.venv-rl/bin/python
# bridge-pybullet/examples/train_ppo.py`. Idempotent: remade only when a requirements file
# changed; the module reinstalled when its build changed.
set -euo pipefail
cd "$(dirname "$0")"
bash setup-bridge.sh >/dev/null
python="${PYTHON:-python3}"
stamp=.venv-rl/requirements.installed
wanted=$(cat ../bridge-pybullet/requirements.txt requirements-rl.txt)
if ! { [[ -x .venv-rl/bin/python ]] && [[ "$(cat "$stamp" 2>/dev/null)" == "$wanted" ]]; }; then
    rm -rf .venv-rl
    "$python" -m venv .venv-rl
    .venv-rl/bin/python -m pip install --quiet --disable-pip-version-check \
        -r ../bridge-pybullet/requirements.txt -r requirements-rl.txt
    site=$(.venv-rl/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
    (cd ../bridge-pybullet && pwd) > "$site/bridge_pybullet.pth"
    echo "$wanted" > "$stamp"
fi
wheel=$(ls ../bridge-pybullet/controller-py/target/wheels/inhand_controller-*.whl)
if ! sha256sum "$wheel" | cut -d' ' -f1 | cmp -s - .venv-rl/controller.installed 2>/dev/null; then
    .venv-rl/bin/python -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps "$wheel"
    sha256sum "$wheel" | cut -d' ' -f1 > .venv-rl/controller.installed
fi
.venv-rl/bin/python -c 'import skrl, jax, inhand.env, inhand_controller' >/dev/null
echo "scripts/.venv-rl ready"
