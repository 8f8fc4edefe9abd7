"""Reruns the figures of docs/results.md and prints, figure by figure, the documented value
beside today's; the last line is `K of N figures as documented`. Exit 0 when all are.

The documented values are read from docs/results.md itself (its tables and sentences), so
the script and the document cannot drift apart unnoticed: a figure the document no longer
states is counted as not as documented. Lockstep runs are deterministic, so a rate, an error
or a count is compared as the document prints it (its rounding). Times depend on the machine
and are compared as the document states them: as ratios measured side by side in one run,
within a factor of RATIO_TOLERANCE.

Usage: python3 scripts/reproduce.py [--quick] [--out DIR] (`bash scripts/reproduce.sh` builds
first). `--quick`: the episodes, MuJoCo's translations, Exp1 and Exp2 on the reporting seeds,
the three engines, one gravity direction of the object benchmark and the engines' speed ratio
(143 s on this project's two-core machine); without it also the other four directions and the whole
evaluation (`inhand report`)."""

import argparse
import json
import pathlib
import re
import statistics
import subprocess
import sys
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
INHAND = REPO / "target" / "release" / "inhand"
RESULTS = REPO / "docs" / "results.md"
# Times vary with the machine's load: a ratio measured side by side is as documented within this factor.
RATIO_TOLERANCE = 1.5
SPEED_RUNS = 5
GRAVITY = {"along the axis": "axis", "sideways": "sideways", "palm down": "palm-down", "thumb down": "thumb-down",
           "palm up": "palm-up"}


class Tally:
    """The figures compared so far."""

    def __init__(self):
        self.rows = []

    def add(self, name, documented, today, same=None):
        same = (documented == today) if same is None else same
        self.rows.append(same)
        mark = "as documented" if same else "DIFFERS"
        if len(str(documented)) > 34 or len(str(today)) > 34:
            print(f"  {name:<58} {mark}\n    documented {documented}\n    today      {today}", flush=True)
        else:
            print(f"  {name:<58} documented {documented!s:<34} today {today!s:<34} {mark}", flush=True)

    def missing(self, name, what):
        self.rows.append(False)
        print(f"  {name:<58} not in docs/results.md ({what})", flush=True)


def inhand(*args, out=None, check=True):
    """`inhand ARGS` (with `--out OUT`); its JSON summary when it prints one."""
    argv = [str(INHAND), *args] + (["--out", str(out)] if out else [])
    done = subprocess.run(argv, capture_output=True, text=True, cwd=REPO)
    if check and done.returncode not in (0, 1):
        raise SystemExit(f"reproduce: `inhand {' '.join(args)}` exited {done.returncode}: {done.stderr.strip()[-300:]}")
    return done


def run_summary(out, *args):
    inhand("run", *args, "--json", out=out)
    return json.loads((out / "summary.json").read_text())


def section(doc, title):
    """The text of the section headed `title` (up to the next heading of its level or above)."""
    match = re.search(rf"^(#+) {re.escape(title)}.*?$", doc, re.M)
    if not match:
        return ""
    level = len(match.group(1))
    rest = doc[match.end():]
    end = re.search(rf"^#{{1,{level}}} ", rest, re.M)
    return rest[:end.start()] if end else rest


def table_rows(text, first_header):
    """The rows (lists of cells) of the Markdown table whose header starts with `first_header`."""
    lines = text.splitlines()
    start = f"| {first_header} |" if first_header else "| |"
    for i, line in enumerate(lines):
        if line.startswith(start):
            rows = []
            for row in lines[i + 2:]:
                if not row.startswith("|"):
                    break
                rows.append([cell.strip() for cell in row.strip().strip("|").split("|")])
            return rows
    return []


def worst_joint(summary):
    name, margin = max(summary["joint_margins"].items(), key=lambda kv: kv[1]["share_within_0_02_rad"])
    return f"{name} {margin['share_within_0_02_rad'] * 100:.1f} %"


def episode_cell(summary, with_grip):
    """An episode as the episodes table prints it: max / final[, grip G N]; worst joint."""
    cell = f"{summary['max_tracking_error_ratio']:.3f} / {summary['final_error_ratio']:.3f}"
    if with_grip:
        cell += f", grip {summary['max_grip_n']:.1f} N"
    return f"{cell}; {worst_joint(summary)}"


def episodes(doc, out, tally):
    text = section(doc, "Episodes")
    rows = table_rows(text, "object")
    if not rows:
        return tally.missing("the episodes table", "its table")
    print(f"the episodes ({len(rows)} rows × 2, `inhand run --object O --motion M --seed 1`)")
    for obj, motion, ideal, noisy in rows:
        for cell, noise in ((ideal, []), (noisy, ["--pos-noise", "0.005", "--force-noise", "0.3"])):
            name = f"{pathlib.Path(obj).stem} {motion}{', noisy' if noise else ''}"
            summary = run_summary(out / "episodes" / name.replace(" ", "-").replace(",", ""), "--object", obj,
                                  "--motion", motion, "--seed", "1", *noise)
            # The grip is printed where it rose past its 1.5 N start by more than 0.1 N.
            today = episode_cell(summary, "grip" in cell)
            grip_hidden = "grip" in cell or summary["max_grip_n"] <= 1.6 + 0.05
            tally.add(name, cell, today, same=cell == today and summary["success"] and grip_hidden)


def mujoco_translations(doc, out, tally):
    match = re.search(r"On MuJoCo \(`--sim mujoco`, noise-free\) the translations' final errors are: (.*?)\.\s", doc, re.S)
    if not match:
        return tally.missing("MuJoCo's translations", "the sentence naming their final errors")
    print("MuJoCo's translations (`inhand run --sim mujoco --motion translate-y`, final error)")
    names = {"cylinder": "cylinder", "sphere": "sphere", "box": "box", "the heavier cylinder":
             "shared/objects/cylinder-heavy.toml", "the capsule": "shared/objects/capsule.toml"}
    for part in " ".join(match.group(1).split()).split(", "):
        label, value = part.rsplit(" ", 1)
        summary = run_summary(out / "mujoco" / label.replace(" ", "-"), "--sim", "mujoco", "--object", names[label],
                              "--motion", "translate-y", "--seed", "1")
        tally.add(f"MuJoCo, {label}", value, f"{summary['final_error_ratio']:.3f}")


def rate_words(rate):
    low, high = rate["ci95"]
    return f"{rate['successes']}/{rate['runs']}, {rate['rate']:.3f} [{low:.2f}, {high:.2f}]"


def reporting_sweeps(doc, out, tally):
    print("Exp1 and Exp2 on the reporting seeds (`inhand sweep --exp E --seed 20001`)")
    for exp in ("Exp1", "Exp2"):
        text = " ".join(section(doc, "The paper's evaluation").split())
        match = re.search(rf"{exp} \*\*(\d+/\d+, [0-9.]+ \[[0-9.]+, [0-9.]+\])\*\*", text)
        if not match:
            tally.missing(f"{exp}, seeds 20001–20100", "its rate")
            continue
        inhand("sweep", "--exp", exp.lower(), "--seed", "20001", "--jobs", "2", out=out / exp.lower())
        sweep = json.loads((out / exp.lower() / "sweep.json").read_text())
        tally.add(f"{exp}, seeds 20001–20100, the paper's formula", match.group(1), rate_words(sweep["paper_rate"]))


def crossval(doc, out, tally):
    rows = table_rows(section(doc, "Three engines"), "object")
    if not rows:
        return tally.missing("the three engines' table", "its table")
    print("three engines (`inhand crossval --engines rapier,pybullet,mujoco,mujoco-py`)")
    inhand("crossval", "--engines", "rapier,pybullet,mujoco,mujoco-py", out=out / "crossval")
    report = json.loads((out / "crossval" / "crossval.json").read_text())
    for obj, motion, errors, forces, joints, rm, rp in rows:
        episode = next(e for e in report["episodes"] if (e["object"], e["motion"]) == (obj, motion))
        runs = {r["engine"]: r for r in episode["runs"]}
        pairs = {tuple(p["engines"]): p for p in episode["pairs"]}
        engines = ("rapier", "pybullet", "mujoco")
        diff = lambda a, b: pairs[(a, b)]["trajectory_diff_max_ratio"]
        today = [" / ".join(f"{runs[e]['summary']['max_tracking_error_ratio']:.3f}" for e in engines),
                 " / ".join(f"{runs[e]['forces']['std_total_n']:.2f}" for e in engines),
                 " / ".join(worst_joint(runs[e]["summary"]) for e in engines),
                 f"{diff('rapier', 'mujoco'):.3f}", f"{diff('rapier', 'pybullet'):.3f}"]
        tally.add(f"engines, {obj} {motion}", "; ".join([errors, forces, joints, rm, rp]), "; ".join(today))


def gravity(doc, out, tally, directions):
    rows = table_rows(section(doc, "Gravity and generalisation"), "gravity")
    rows = [row for row in rows if row[0] in directions]
    if len(rows) < len(directions):
        return tally.missing("the gravity table", f"rows {directions}")
    print("the object benchmark (`inhand bench objects --n 200 --seed 2000 --gravity G`: all 200, friction ≥ 0.4, "
          "150–300 g, spheres)")
    for row in rows:
        name = row[0]
        place = out / "objects" / GRAVITY[name]
        inhand("bench", "objects", "--n", "200", "--seed", "2000", "--jobs", "2", "--gravity", GRAVITY[name], out=place)
        report = json.loads((place / "objects.json").read_text())
        rates = report["rates"]
        words = lambda rate: f"{rate['rate']:.3f} [{rate['ci95'][0]:.2f}, {rate['ci95'][1]:.2f}]"
        # Each object row is its draw (shape, mass, …) and its result.
        held = lambda keep: sum(1 for o in report["objects"] if keep(o) and o["result"]["success"])
        today = [words(rates["overall"]), words(rates["friction_from_0_4"]),
                 str(held(lambda d: 0.15 <= d["mass_kg"] <= 0.3)), str(held(lambda d: d["shape"] == "sphere"))]
        documented = [row[1], row[2].strip("*"), row[5], row[6]]
        tally.add(f"gravity {name}", "; ".join(documented), "; ".join(today))


def speed_ratio(doc, out, tally):
    rows = table_rows(section(doc, "MuJoCo in Rust"), "")
    row = next((r for r in rows if r[0].startswith("the default episode, wall")), None)
    if row is None:
        return tally.missing("rapier ÷ MuJoCo, the default episode's wall time", "its row")
    print(f"speed (the default episode's wall time, start-up included, {SPEED_RUNS} alternated runs each, medians)")
    walls = {"rapier": [], "mujoco": []}
    for k in range(SPEED_RUNS):
        for sim in walls:
            start = time.perf_counter()
            inhand("run", "--sim", sim, out=out / "speed" / f"{sim}-{k}")
            walls[sim].append(time.perf_counter() - start)
    ratio = statistics.median(walls["rapier"]) / statistics.median(walls["mujoco"])
    documented = float(row[3])
    tally.add("rapier ÷ MuJoCo, the default episode's wall time", f"{documented:.1f}", f"{ratio:.1f}",
              same=documented / RATIO_TOLERANCE <= ratio <= documented * RATIO_TOLERANCE)


def evaluation(doc, out, tally):
    text = section(doc, "The paper's evaluation")
    worst = re.search(r"\| worst max tracking error.*?\| ([0-9.]+) %", text)
    rate = re.search(r"\| success rate, Exp1 \+ Exp2, step, the paper's formula \| \*\*([0-9.]+ \[[0-9.]+, [0-9.]+\] "
                     r"\(\d+/\d+\))\*\*", text)
    if not (worst and rate):
        return tally.missing("the whole evaluation", "its table")
    print("the whole evaluation (`inhand report`)")
    inhand("report", "--jobs", "2", out=out / "report")
    summaries = (json.loads(p.read_text()) for p in (out / "report" / "episodes").glob("*/summary.json"))
    tracking = max(s["max_tracking_error_ratio"] for s in summaries)
    tally.add("the worst max tracking error, Fig. 7–9", worst.group(1), f"{tracking * 100:.1f}")
    rates = [json.loads((out / "report" / exp / "sweep.json").read_text())["paper_rate"] for exp in ("exp1", "exp2")]
    successes, runs = sum(r["successes"] for r in rates), sum(r["runs"] for r in rates)
    low, high = wilson(successes, runs)
    tally.add("Exp1 + Exp2, seeds 1–100, the paper's formula", rate.group(1),
              f"{successes / runs:.3f} [{low:.2f}, {high:.2f}] ({successes}/{runs})")


def wilson(successes, runs, z=1.959963984540054):
    """The 95 % Wilson interval of a rate, as inhand's studies give it."""
    p = successes / runs
    centre = (p + z * z / (2 * runs)) / (1 + z * z / runs)
    half = z * ((p * (1 - p) / runs + z * z / (4 * runs * runs)) ** 0.5) / (1 + z * z / runs)
    return centre - half, centre + half


def main():
    p = argparse.ArgumentParser(prog="reproduce", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="a documented subset (143 s on two cores)")
    p.add_argument("--out", default=str(REPO / "runs" / "reproduce"))
    args = p.parse_args()
    if not INHAND.is_file():
        raise SystemExit(f"reproduce: no {INHAND}: build it first (bash scripts/reproduce.sh does)")
    out = pathlib.Path(args.out)
    doc = RESULTS.read_text()
    tally = Tally()
    started = time.monotonic()
    episodes(doc, out, tally)
    mujoco_translations(doc, out, tally)
    reporting_sweeps(doc, out, tally)
    crossval(doc, out, tally)
    gravity(doc, out, tally, ["along the axis"] if args.quick else list(GRAVITY))
    speed_ratio(doc, out, tally)
    if not args.quick:
        evaluation(doc, out, tally)
    print(f"({time.monotonic() - started:.0f} s)")
    print(f"{sum(tally.rows)} of {len(tally.rows)} figures as documented")
    sys.exit(0 if all(tally.rows) else 1)


if __name__ == "__main__":
    main()
