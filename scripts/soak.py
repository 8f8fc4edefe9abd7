"""The soak: N short episodes of the built `inhand`, cycling through objects, motions, core
placements and both event kinds, each under a hang timeout. Every episode must end with a
summary judged by the recorder — a success, or a failure it judged (a failure class, or the
final error above the bound) — and `inhand`'s exit status must agree with it; anything else (a hang, a missing summary, a crash, a status
without a class, a file left in /dev/shm) is unexplained: the soak runs alone on the machine. Prints one line per 500 episodes and the totals; exit 1 on any
hang or unexplained failure. Usage: [SIM=rapier|mujoco] python3 scripts/soak.py [N] [OUT]

`MIX=1` mixes in what runs through the Python binding of the runtime: every engine (rapier,
MuJoCo in Rust, PyBullet, MuJoCo in Python) and, every other episode, a Python controller
(`examples/hold.py`, which holds: its episodes end with the final error above the bound), and
every fifth episode `kill -9` of one of the run's processes at a random moment. A killed
run is explained when `inhand` exits 1 saying which process died and its summary (written from
the log) says `component_died`, or, killed as the episode ended, is the one the recorder had
written; the killed process's shared memory is removed by the launcher.
The Python engines and controller need the bridge's environment (`bash scripts/setup-bridge.sh`)."""

import itertools
import json
import os
import pathlib
import random
import shutil
import subprocess
import sys
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
# The binary under test (`INHAND_BIN`: a copy, so that a rebuild during the soak cannot swap it).
INHAND = pathlib.Path(os.environ.get("INHAND_BIN", REPO / "target" / "release" / "inhand"))
HANG_S = 60
# The engine under test (`SIM`): rapier, or MuJoCo in Rust; both step on futex or socket events.
SIM = os.environ.get("SIM", "rapier")
MIX = os.environ.get("MIX") == "1"
ENGINES = ("rapier", "mujoco", "pybullet", "mujoco-py")
HOLD = f"python:{REPO / 'bridge-pybullet' / 'examples' / 'hold.py'}:Hold"

# Short episodes (the default phases, a quicker motion and hold) so that thousands fit an hour.
CONFIG = """[timing]
motion_s = 0.3
figure_eight_s = 1.0
hold_s = 0.2
"""


class Killed:
    """A finished run whose process `killed` (or None: it ended first) was killed."""

    def __init__(self, returncode, stderr, killed):
        self.returncode, self.stderr, self.killed = returncode, stderr, killed


def run_killing(args, chance):
    """Runs `args`, and `kill -9`s one of the launcher's children at a random moment."""
    launcher = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(chance.uniform(0.05, 0.4))
    children = subprocess.run(["pgrep", "-P", str(launcher.pid)], capture_output=True, text=True).stdout.split()
    killed = None
    if children:
        victim = chance.choice(children)
        name = pathlib.Path(f"/proc/{victim}/cmdline")
        try:
            words = name.read_bytes().split(b"\0")
            killed = " ".join(w.decode() for w in words[:3])
            os.kill(int(victim), 9)
        except (OSError, ValueError):
            killed = None
    _, stderr = launcher.communicate(timeout=HANG_S)
    # A process killed as the episode ended may leave a run that succeeded: judged as any other.
    return Killed(launcher.returncode, stderr, killed if launcher.returncode != 0 else None)


def shm_files():
    """inhand's files in /dev/shm (iceoryx2's, with the run's prefix)."""
    found = set()
    # os.walk passes over directories that vanish while it looks (a run ending beside it).
    for root, _, files in os.walk("/dev/shm"):
        top = pathlib.Path(root).relative_to("/dev/shm").parts
        found |= {pathlib.Path(root, name) for name in files if (top[0] if top else name).startswith("inhand")}
    return found


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 5000
    out = pathlib.Path(sys.argv[2] if len(sys.argv) > 2 else "/tmp/inhand-soak")
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    config = out / "short.toml"
    config.write_text(CONFIG)
    combos = itertools.cycle(itertools.product(
        ("core", "split", "free"), ("futex", "socket"), ("cylinder", "sphere", "box"),
        ("translate-y", "rotate-y", "figure-eight"),
    ))
    shm_before = shm_files()
    left = set()
    tally = {"success": 0, "classed": {}, "hangs": 0, "unexplained": []}
    started = time.monotonic()
    chance = random.Random(7)
    for k in range(n):
        placement, events, obj, motion = next(combos)
        run_dir = out / "runs" / f"{k}"
        sim = ENGINES[(k // 2) % len(ENGINES)] if MIX else SIM
        args = [str(INHAND), "run", "--sim", sim, "--object", obj, "--motion", motion, "--seed", str(k), "--config", str(config),
                "--placement", placement, "--events", events, "--out", str(run_dir), "--json"]
        if k % 2:
            args += ["--pos-noise", "0.005", "--force-noise", "0.3"]
        if MIX and k % 2:
            args += [f"--controller={HOLD}"]
        kill = MIX and k % 5 == 4
        try:
            done = run_killing(args, chance) if kill else subprocess.run(args, capture_output=True, text=True, timeout=HANG_S)
        except subprocess.TimeoutExpired:
            tally["hangs"] += 1
            tally["unexplained"].append((k, " ".join(args[2:]), f"no end within {HANG_S} s"))
            continue
        summary_file = run_dir / "summary.json"
        why = None
        if kill and done.killed is None:
            done = subprocess.CompletedProcess(args, done.returncode, "", done.stderr)
        if kill and getattr(done, "killed", None) is not None:
            tally["killed"] = tally.get("killed", 0) + 1
            summary = json.loads(summary_file.read_text()) if summary_file.is_file() else {}
            last = done.stderr.strip().splitlines()[-1:] or [""]
            # Killed as it ended, a run keeps the summary the recorder had written (the run still
            # fails: a process of it died, and what it had left to write is missing).
            judged = summary.get("failure") == "component_died" or summary.get("success") is not None
            if done.returncode != 1 or not judged or "died" not in last[0]:
                why = f"killed {done.killed}: exit {done.returncode}, failure {summary.get('failure')}: {last[0][-200:]}"
        elif not summary_file.is_file():
            why = f"no summary (exit {done.returncode}): {done.stderr.strip()[-300:]}"
        else:
            summary = json.loads(summary_file.read_text())
            if summary["success"]:
                tally["success"] += 1
                if done.returncode != 0:
                    why = f"a success but exit {done.returncode}"
            else:
                # A failure class, or none: the final error above the bound (judged all the same).
                judged = summary.get("failure") or "final_error_above_bound"
                tally["classed"][judged] = tally["classed"].get(judged, 0) + 1
                if done.returncode not in (0, 1):
                    why = f"a judged failure but exit {done.returncode}"
        # Whatever a run leaves in shared memory is its launcher's to remove, a killed process's too.
        new = shm_files() - shm_before - left
        if new and not why:
            killed = getattr(done, "killed", None)
            why = f"left {len(new)} file(s) in /dev/shm ({', '.join(sorted(p.name for p in new))[:200]})" + (
                f", {killed} killed" if killed else "")
        left |= new
        if why:
            tally["unexplained"].append((k, " ".join(args[2:]), why))
        # Keep the logs of what is unexplained only: thousands of logs fill a disk.
        if not why:
            shutil.rmtree(run_dir, ignore_errors=True)
        if (k + 1) % 500 == 0:
            print(f"{k + 1} episodes, {time.monotonic() - started:.0f} s: {tally['success']} successes, "
                  f"classed failures {tally['classed']}, {tally['hangs']} hangs, "
                  f"{len(tally['unexplained'])} unexplained", flush=True)
    wall = time.monotonic() - started
    print(json.dumps({"episodes": n, "wall_s": round(wall), "successes": tally["success"],
                      "classed_failures": tally["classed"], "killed": tally.get("killed", 0), "hangs": tally["hangs"],
                      "unexplained": tally["unexplained"][:20], "unexplained_count": len(tally["unexplained"])}))
    print(f"files the soak left in /dev/shm: {len(shm_files() - shm_before)}")
    sys.exit(1 if tally["hangs"] or tally["unexplained"] else 0)


if __name__ == "__main__":
    main()
