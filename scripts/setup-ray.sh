#!/usr/bin/env bash
# Sets up the Ray driver's Python environment, scripts/.venv, with the pinned Ray of
# requirements-ray.txt (about 230 MB), for `scripts/.venv/bin/python scripts/ray_shards.py`
# and its test. Idempotent: it does nothing when the environment matches the requirements.
set -euo pipefail
cd "$(dirname "$0")"
python="${PYTHON:-python3}"
stamp=.venv/requirements.installed
if [[ -x .venv/bin/python ]] && cmp -s requirements-ray.txt "$stamp" 2>/dev/null; then
    exit 0
fi
rm -rf .venv
"$python" -m venv .venv
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r requirements-ray.txt
cp requirements-ray.txt "$stamp"
.venv/bin/python -c 'import ray' >/dev/null
echo "scripts/.venv ready"
