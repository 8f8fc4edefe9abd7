"""`python -m bridge_pybullet` refuses bad input with one line naming the cause and exit
code 2, before it opens any shared memory."""

import os
import subprocess
import sys


def bridge(*args, env=None):
    return subprocess.run(
        [sys.executable, "-m", "bridge_pybullet", "--run-id", f"py{os.getpid()}cli", "--out", "/tmp/inhand-pytest-cli", *args],
        capture_output=True,
        text=True,
        env={**os.environ, **(env or {})},
        timeout=60,
    )


def last_line(result):
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    return lines[-1]


def test_an_unknown_object_is_named(inhand):
    result = bridge("--object", "teapot", "--inhand", inhand)
    assert result.returncode == 2
    assert last_line(result).startswith("bridge-pybullet: error:") and "teapot" in last_line(result)
    assert "Traceback" not in result.stderr


def test_a_malformed_config_is_named(inhand, tmp_path):
    config = tmp_path / "bad.toml"
    config.write_text("[controller]\nk_p = nan\n")
    result = bridge("--config", str(config), "--inhand", inhand)
    assert result.returncode == 2
    assert "bad.toml" in last_line(result)


def test_realtime_is_refused():
    result = bridge("--realtime")
    assert result.returncode == 2
    assert "--realtime" in last_line(result) and "lockstep" in last_line(result)


def test_a_missing_inhand_binary_is_named():
    result = bridge("--inhand", "/nonexistent/inhand")
    assert result.returncode == 2
    assert "/nonexistent/inhand" in last_line(result)
