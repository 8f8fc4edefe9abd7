"""`pip install ./bridge-pybullet` into a new virtual environment installs the distribution
`inhand`: the Python packages and inhand's Rust module built in (maturin as the build
backend), with which the Gymnasium environment is made."""

import os
import pathlib
import subprocess
import sys

PACKAGE = pathlib.Path(__file__).resolve().parents[1]


def test_pip_installs_inhand_with_its_rust_module_into_a_new_environment(tmp_path, inhand):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = venv / "bin" / "python"
    # The bridge's own build directory: cargo then rebuilds only what changed.
    env = {**os.environ, "CARGO_TARGET_DIR": str(PACKAGE / "controller-py" / "target")}
    installed = subprocess.run([str(python), "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
                                str(PACKAGE)], env=env, capture_output=True, text=True)
    assert installed.returncode == 0, installed.stderr[-3000:]
    listed = subprocess.run([str(python), "-m", "pip", "show", "inhand"], capture_output=True, text=True).stdout
    assert "Name: inhand" in listed
    check = ("import inhand, inhand_controller, gymnasium; "
             "env = gymnasium.make('inhand/InHand-v0'); env.close(); "
             "print(inhand_controller.__file__)")
    made = subprocess.run([str(python), "-c", check], cwd=tmp_path, capture_output=True, text=True,
                          env={**os.environ, "INHAND_BIN": inhand, "PYTHONPATH": ""})
    assert made.returncode == 0, made.stderr[-3000:]
    assert str(venv) in made.stdout, "inhand_controller came from the new environment"
