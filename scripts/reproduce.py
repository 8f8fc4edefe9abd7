"""Reruns the figures of docs/results.md and prints, figure by figure, the documented value
beside today's; the last line is `K of N figures as documented`. Exit 0 when all are.

The documented values are read from docs/results.md itself (its tables and sentences; for the
sensor models' episodes, docs/sensors.md; for the sensitivity and the factorial, the run pages
kept in docs/sensitivity/ and docs/factorial/), so the script and the document cannot drift
apart unnoticed: a figure the document no longer states is counted as not as documented.
Lockstep runs are deterministic, so a rate, an error or a count is compared as the document
prints it (its rounding). Times depend on the machine and are compared as the document states
them: ratios measured side by side in one run within a factor of RATIO_TOLERANCE, ranges
widened by that factor; system calls and context switches per cycle within a tenth.

Usage: python scripts/reproduce.py [--quick] [--only PART,...] [--reuse] [--out DIR], with the
bridge's Python (`bash scripts/reproduce.sh` builds first and uses it). `--quick` runs the parts
marked quick in PARTS; without it every part runs. `--reuse` compares the runs already in
--out instead of rerunning them (the timed ones are always rerun).

Not rerun: the profile and start-up times, the criterion micro-benchmarks and the test suite's
times (results.md gives their commands), and docs/python.md's figures (`python -m inhand.bench`).
Each part's episode logs are deleted once its runs are done (`--keep-logs` keeps them: about
30 GB for the whole run)."""

import argparse
import collections
import json
import pathlib
import re
import statistics
import subprocess
import sys
import time

REPO = pathlib.Path(__file__).resolve().parents[1]
# The episode log's reader (numpy), from the bridge's environment that reproduce.sh runs this in.
sys.path.insert(0, str(REPO / "bridge-pybullet"))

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


# With --reuse, a run whose directory has this marker is not run again (times are always rerun).
DONE = ".reproduced"
REUSE = False


def inhand(*args, out=None, timed=False):
    """`inhand ARGS` (with `--out OUT`), unless --reuse finds OUT already run; exit 0 or 1 (a
    failed episode) is a result, anything else ends the script."""
    if REUSE and not timed and out is not None and (out / DONE).is_file():
        return
    argv = [str(INHAND), *args] + (["--out", str(out)] if out else [])
    done = subprocess.run(argv, capture_output=True, text=True, cwd=REPO)
    if done.returncode not in (0, 1):
        raise SystemExit(f"reproduce: `inhand {' '.join(args)}` exited {done.returncode}: {done.stderr.strip()[-300:]}")
    if out is not None:
        (out / DONE).touch()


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


def joined(cells):
    return " | ".join(cells)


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


FAILURE_WORDS = [("object_lost", "lost", "lost"), ("grasp", "grasp", "grasp"),
                 ("finger_collision", "collision", "collisions"), ("surface_change", "surface change", "surface changes"),
                 ("timeout", "timeout", "timeouts"), ("component_died", "dead component", "dead components"),
                 ("inaccurate", "above the bound", "above the bound")]


def failure_counts(words):
    """"2 lost, 1 collision" (or "none") as {"object_lost": 2, "finger_collision": 1}."""
    counts = {}
    for part in words.split(", ") if words not in ("none", "") else []:
        n, what = part.split(" ", 1)
        key = next(k for k, one, many in FAILURE_WORDS if what in (one, many))
        counts[key] = int(n)
    return counts


def failure_words(rates):
    """A benchmark's failures (`rates` of objects.json) as the gravity tables print them."""
    counts = dict(rates["failures"], inaccurate=rates["inaccurate"])
    parts = [f"{counts[k]} {one if counts[k] == 1 else many}" for k, one, many in FAILURE_WORDS if counts.get(k)]
    return ", ".join(parts) or "none"


def rate_cell(rate):
    return f"{rate['rate']:.3f} [{rate['ci95'][0]:.2f}, {rate['ci95'][1]:.2f}]"


def band(rates, key, name):
    """One band of a benchmark's rates (`by_mass_g` "150–300", `by_shape` "sphere")."""
    return dict(rates[key])[name]


def objects_cells(rates):
    """A benchmark's rates as the gravity table's cells: all, friction ≥ 0.4, 150–300 g and
    spheres held, failures."""
    return [rate_cell(rates["overall"]), rate_cell(rates["friction_from_0_4"]),
            str(band(rates, "by_mass_g", "150–300")["successes"]), str(band(rates, "by_shape", "sphere")["successes"]),
            failure_words(rates)]


def compare_objects_row(tally, name, row, rates):
    """A gravity table's row (its label, then the cells `objects_cells` gives) against a run's rates."""
    documented, today = [row[1], row[2].strip("*"), *row[3:6]], objects_cells(rates)
    tally.add(name, "; ".join(documented), "; ".join(today),
              same=documented[:4] == today[:4] and failure_counts(documented[4]) == failure_counts(today[4]))


def gravity(doc, out, tally, directions):
    text = section(doc, "Gravity and generalisation")
    rows = {row[0]: row for row in table_rows(text, "gravity | all 200")}
    if not all(d in rows for d in directions):
        return tally.missing("the gravity table", f"rows {directions}")
    print("the object benchmark (`inhand bench objects --n 200 --seed 2000 --gravity G`; palm and thumb down with "
          "`--compare` a file setting `carry_load = false`)")
    load_off = out / "objects" / "load-off.toml"
    load_off.parent.mkdir(parents=True, exist_ok=True)
    load_off.write_text("[controller]\ncarry_load = false\n")
    sags = {row[0]: row[1:] for row in table_rows(text, "gravity | 10–50 g")}
    for name in directions:
        row = rows[name]
        compare = name in ("palm down", "thumb down")
        place = out / "objects" / (GRAVITY[name] + ("-compare" if compare else ""))
        inhand("bench", "objects", "--n", "200", "--seed", "2000", "--jobs", "2", "--gravity", GRAVITY[name],
               *(["--compare", str(load_off)] if compare else []), out=place)
        report = json.loads((place / "objects.json").read_text())
        compare_objects_row(tally, f"gravity {name}", row, report["rates"])
        sag_rows = [(name, "load plan", report["rates"])]
        if compare:
            off = rows.get(f"{name}, load plan off")
            if off is None:
                tally.missing(f"gravity {name}, load plan off", "its row")
            else:
                compare_objects_row(tally, f"gravity {name}, load plan off", off, report["compare_rates"])
            sag_rows.append((name, "load plan off", report["compare_rates"]))
        for direction, plan, figures in sag_rows:
            label = f"{direction}, {plan}"
            if label not in sags:
                continue
            today = [f"{s['median_ratio']:.3f} ({s['max_ratio']:.3f})" for _, s in figures["sag_by_mass_g"]]
            tally.add(f"the hold's sag, {label}", joined(sags[label]), joined(today))


def gravity_realistic(doc, out, tally):
    text = section(doc, "Gravity and generalisation")
    rows = table_rows(text, "gravity | friction ≥ 0.4 (176) | all 200")
    if not rows:
        return tally.missing("the gravity table on the realistic sensor", "its table")
    print("the object benchmark on the realistic sensor (`inhand bench objects --n 200 --seed 2000 --gravity G "
          "--sensor realistic`)")
    for name, friction, every, failures in rows:
        place = out / "objects-realistic" / GRAVITY[name]
        inhand("bench", "objects", "--n", "200", "--seed", "2000", "--jobs", "2", "--gravity", GRAVITY[name],
               "--sensor", "realistic", out=place)
        rates = json.loads((place / "objects.json").read_text())["rates"]
        today = [rate_cell(rates["friction_from_0_4"]), f"{rates['overall']['rate']:.3f}", failure_words(rates)]
        documented = [friction.strip("*"), every, failures]
        tally.add(f"gravity {name}, realistic", "; ".join(documented), "; ".join(today),
                  same=documented[:2] == today[:2] and failure_counts(failures) == failure_counts(today[2]))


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
    means = re.search(r"Exp1 ([0-9.]+)–([0-9.]+) % \(the largest at σ_p ([0-9.]+) cm\), Exp2 ([0-9.]+)–([0-9.]+) %",
                      " ".join(text.split()))
    sweeps = [json.loads((out / "report" / exp / "sweep.json").read_text()) for exp in ("exp1", "exp2")]
    if means:
        levels = [[level["final_error_mean"] * 100 for level in sweep["levels"]] for sweep in sweeps]
        noisiest = sweeps[0]["levels"][levels[0].index(max(levels[0]))]["pos_noise_m"] * 100
        tally.add("the mean final error per level: Exp1 (worst σ_p), Exp2", f"{means.group(1)}–{means.group(2)} % "
                  f"({means.group(3)} cm), {means.group(4)}–{means.group(5)} %", f"{min(levels[0]):.1f}–{max(levels[0]):.1f} % "
                  f"({noisiest:g} cm), {min(levels[1]):.1f}–{max(levels[1]):.1f} %")
    else:
        tally.missing("the mean final error per level", "its sentence")
    pooled = re.search(r"\| success rate, Exp1 \+ Exp2, the paper's formula \| \*\*(.*?)\*\*",
                       (out / "report" / "report.md").read_text())
    tally.add("Exp1 + Exp2, seeds 1–100, the paper's formula", rate.group(1), pooled.group(1) if pooled else "no rate")


# ---- the studies: the ablation, the map, sensitivity, the factorial ----

def compare_tables(tally, name, documented_rows, today_rows, key_cells=1):
    """One figure per documented row: its cells beside today's row of the same key (its first
    `key_cells` cells)."""
    today = {tuple(r[:key_cells]): r for r in today_rows}
    for row in documented_rows:
        got = today.get(tuple(row[:key_cells]))
        tally.add(f"{name}, {' '.join(row[:key_cells])}", joined(row[key_cells:]),
                  joined(got[key_cells:]) if got else "no such row today")


def compare_whole_table(tally, name, documented_rows, today_rows):
    """One figure for a whole table (a study's own page): the rows that differ, named."""
    differing = [r for r in documented_rows if r not in today_rows]
    extra = len(today_rows) - len(documented_rows)
    today = f"{len(today_rows)} rows" + (f", {len(differing)} differ: {joined(differing[0])} …" if differing else "")
    tally.add(name, f"{len(documented_rows)} rows", today, same=not differing and extra == 0)


def ablation(doc, out, tally):
    text = section(doc, "The ablation")
    rows = table_rows(text, "controller")
    if not rows:
        return tally.missing("the ablation", "its table")
    print("the ablation and the map (`inhand ablate`: seven rows × Exp1 + Exp2 on seeds 1–100, and the map)")
    inhand("ablate", "--jobs", "2", out=out / "ablation")
    today = table_rows((out / "ablation" / "ablation.md").read_text(), "controller")
    compare_tables(tally, "ablation", rows, today)


def planner_map(doc, out, tally):
    text = " ".join(section(doc, "Where the paper's planner works").split())
    collide = re.search(r"The paper's controller collides in (\d+) of the (\d+) cells\*\* \(the other (\d+), at μ "
                        r"([0-9.]+), ([a-z ]+)\)", text)
    outer = re.search(r"first and ring fingers' lie \*\*([0-9.]+)° \((\d+) mm spread\) to ([0-9.]+)° \((\d+) mm\)", text)
    inner = re.search(r"thumb's and middle finger's planned forces lie (\d+)–(\d+)° off", text)
    held = re.search(r"plans every force within ([0-9.]+)° of its normal.*?succeeds in (\d+) of the (\d+) cells", text)
    if not (collide and outer and inner and held):
        return tally.missing("the map", "its sentences")
    path = out / "ablation" / "map" / "map.json"
    if not path.is_file():
        return tally.missing("the map", f"{path} (run with the ablation)")
    cells = json.loads(path.read_text())["cells"]
    paper = [c for c in cells if c["preset"] == "paper"]
    mine = [c for c in cells if c["preset"] == "inhand"]
    collided = [c for c in paper if c["outcome"] == "finger_collision"]
    other = [c for c in paper if c["outcome"] != "finger_collision"]
    words = {"object_lost": "lose the object", "grasp": "fail the grasp", "success": "succeed"}
    others = "; ".join(sorted({f"μ {c['friction']:g} {words.get(c['outcome'], c['outcome'])}" for c in other}))
    tally.add("the map, the paper's controller's collisions; the other cells",
              f"{collide.group(1)} of {collide.group(2)}; the other {collide.group(3)}: μ {float(collide.group(4)):g} "
              f"{collide.group(5)}", f"{len(collided)} of {len(paper)}; the other {len(other)}: {others}")
    angled = [c for c in paper if c["force_normal_angle_deg"]]
    outer_angle = lambda c: statistics.median([c["force_normal_angle_deg"][1], c["force_normal_angle_deg"][3]])
    spreads = sorted({c["spread_m"] for c in angled})
    at = lambda spread: statistics.median(outer_angle(c) for c in angled if c["spread_m"] == spread)
    tally.add("the map, the outer fingers' angle at the smallest and largest spread",
              f"{outer.group(1)}° ({outer.group(2)} mm) to {outer.group(3)}° ({outer.group(4)} mm)",
              f"{at(spreads[0]):.1f}° ({spreads[0] * 1000:.0f} mm) to {at(spreads[-1]):.1f}° ({spreads[-1] * 1000:.0f} mm)")
    inner_angles = [c["force_normal_angle_deg"][i] for c in angled for i in (0, 2)]
    tally.add("the map, the thumb's and middle finger's angles", f"{inner.group(1)}–{inner.group(2)}°",
              f"{min(inner_angles):.0f}–{max(inner_angles):.0f}°")
    worst = max(c["worst_angle_deg"] for c in mine if c["worst_angle_deg"] is not None)
    tally.add("the map, inhand's largest force–normal angle; its successes",
              f"{held.group(1)}°; {held.group(2)} of {held.group(3)}",
              f"{worst:.1f}°; {sum(c['success'] for c in mine)} of {len(mine)}")


def paper_sphere(doc, out, tally):
    text = " ".join(section(doc, "Where the paper's planner works").split())
    match = re.search(r"succeed in (\d+) of (\d+) episodes \(maximum tracking error ([0-9.]+)–([0-9.]+) %\), while the "
                      r"same (\d+) of the box and (\d+) of the cylinder all end in finger collisions", text)
    if not match:
        return tally.missing("the paper's planner on the sphere", "its sentence")
    print("the paper's planner on the sphere, the box, the cylinder (`inhand run --preset paper`, "
          "noise-free seed 1 and the paper's noise seeds 1–3)")
    results = {}
    for obj in ("sphere", "box", "cylinder"):
        results[obj] = []
        for motion in ("translate-y", "rotate-y", "figure-eight"):
            for noise, seed in (([], 1), *((["--pos-noise", "0.005", "--force-noise", "0.3"], s) for s in (1, 2, 3))):
                name = f"{obj}-{motion}-{'noisy' if noise else 'ideal'}-{seed}"
                results[obj].append(run_summary(out / "paper-planner" / name, "--preset", "paper", "--object", obj,
                                                "--motion", motion, "--seed", str(seed), *noise))
    sphere = results["sphere"]
    errors = [s["max_tracking_error_ratio"] * 100 for s in sphere]
    collided = {obj: sum(s["failure"] == "finger_collision" for s in results[obj]) for obj in ("box", "cylinder")}
    tally.add("the paper's planner: the sphere, then the box's and cylinder's collisions",
              f"{match.group(1)} of {match.group(2)} ({match.group(3)}–{match.group(4)} %); {match.group(5)}, {match.group(6)}",
              f"{sum(s['success'] for s in sphere)} of {len(sphere)} ({min(errors):.1f}–{max(errors):.1f} %); "
              f"{collided['box']}, {collided['cylinder']}")


def sensitivity(doc, out, tally):
    text = " ".join(section(doc, "Sensitivity").split())
    flips = re.search(r"\*\*(\d+) flips in (\d+) runs", text)
    hold = re.search(r"With the preset all (\d+) hold", text)
    page = REPO / "docs" / "sensitivity" / "sensitivity.md"
    if not (flips and hold and page.is_file()):
        return tally.missing("the sensitivity study", "its sentences or docs/sensitivity/sensitivity.md")
    print("sensitivity (`inhand ablate --sensitivity --jobs 2`: 37 keys × 2 × 9 episodes × 2 engines × 2 sensors)")
    inhand("ablate", "--sensitivity", "--jobs", "2", out=out / "sensitivity")
    report = json.loads((out / "sensitivity" / "sensitivity.json").read_text())
    today_page = (out / "sensitivity" / "sensitivity.md").read_text()
    today_flips = re.search(r"^(\d+) flips in (\d+) runs", today_page, re.M)
    tally.add("sensitivity, flips in runs", f"{flips.group(1)} in {flips.group(2)}",
              f"{today_flips.group(1)} in {today_flips.group(2)}" if today_flips else "no count")
    tally.add("sensitivity, episodes held with the preset", hold.group(1), str(sum(report["baseline_held"])))
    documented = page.read_text()
    compare_whole_table(tally, "sensitivity, the table of flips per key (docs/sensitivity)",
                        table_rows(documented, "key"), table_rows(today_page, "key"))
    flip_list = lambda page_text: table_rows(page_text[page_text.index(" flips in "):], "key")
    compare_whole_table(tally, "sensitivity, the list of flips (docs/sensitivity)", flip_list(documented),
                        flip_list(today_page))


def doc_number(cell):
    """A table cell as results.md prints a final error: whole numbers from 10 on."""
    try:
        value = float(cell)
    except ValueError:
        return "–" if cell in ("-", "–") else cell
    return f"{value:.0f}" if value >= 10 else cell


def factorial(doc, out, tally):
    text = section(doc, "Reproducing the paper")
    flat = " ".join(text.split())
    none = re.search(r"\*\*(\d+) of (\d+) in each of the (\d+) cells\*\*", flat)
    replayed = re.search(r"\((\d+) of (\d+) differed\)", flat)
    pooled = table_rows(text, "u | engine")
    mechanism = table_rows(text, "u | force branch from")
    page = REPO / "docs" / "factorial" / "factorial.md"
    if not (none and replayed and pooled and mechanism and page.is_file()):
        return tally.missing("the factorial", "its sentences, its two tables or docs/factorial/factorial.md")
    print("the factorial (`inhand ablate --factorial --cell-runs 20 --jobs 2`: 72 cells × 20 runs)")
    place = out / "factorial"
    inhand("ablate", "--factorial", "--cell-runs", "20", "--jobs", "2", out=place)
    report = json.loads((place / "factorial.json").read_text())
    cells = report["rows"]
    tally.add("factorial, successes per cell", f"{none.group(1)} of {none.group(2)} in each of {none.group(3)}",
              f"{max(c['successes'] for c in cells)} of {min(c['runs'] for c in cells)} at most in each of {len(cells)}",
              same=all(c["successes"] == int(none.group(1)) and c["runs"] == int(none.group(2)) for c in cells)
              and len(cells) == int(none.group(3)))
    tally.add("factorial, replays that differed", f"{replayed.group(1)} of {replayed.group(2)}",
              f"{sum(c['replays_inexact'] for c in cells)} of {sum(c['runs'] for c in cells)}")
    compare_whole_table(tally, "factorial, the cells' table (docs/factorial)", table_rows(page.read_text(), "u"),
                        table_rows((place / "factorial.md").read_text(), "u"))
    engines = {"rapier": "rapier", "MuJoCo, elliptic": "mujoco-elliptic", "MuJoCo, pyramidal": "mujoco-pyramidal"}
    for reading, engine, *documented in pooled:
        chosen = [c for c in cells if c["reading"] == reading and c["engine"] == engines.get(engine)]
        runs = [json.loads(p.read_text()) for c in chosen for p in (place / c["cell"]).glob("run-*/summary.json")]
        collided = [s for s in runs if s["failure"] == "finger_collision"]
        within = sum(s["final_error_ratio"] <= 0.2 for s in collided)
        today = [str(sum(c["failures"]["grasp"] for c in chosen)), str(sum(c["failures"]["finger_collision"] for c in chosen)),
                 str(within) if collided else "–"]
        tally.add(f"factorial pooled, {reading} on {engine}", joined(documented), joined(today))
    touch = re.search(r"the outer contacts close at ([0-9.]+–[0-9.]+) mm/s each .*?the first touch comes ([0-9.]+–[0-9.]+) s "
                      r"after the release\. That holds in (\d+) of the (\d+) accumulating cells; in the other (\d+) .*?"
                      r"In (\d+) of the \d+ it comes before the step.*?mean \|∫Δf\| is ([0-9.]+–[0-9.]+) of the limit", flat)
    if touch:
        tally.add("factorial, the accumulating cells' slide, touch, cells, before the step, integrals",
                  "; ".join(touch.groups()), "; ".join(accumulating_touch(cells)))
    else:
        tally.missing("factorial, the accumulating cells' touch", "its sentence")
    best_cells(text, place, out, tally)
    table = table_rows((place / "factorial.md").read_text(), "u")
    names = {"grasp": "from-grasp", "release": "from-release", "rapier": "rapier", "MuJoCo elliptic": "mujoco-elliptic",
             "MuJoCo pyramidal": "mujoco-pyramidal"}
    for reading, branch, engine, *documented in mechanism:
        row = next((r for r in table if r[:5] == [reading, "normal", names[branch], names[engine], "22mm"]), None)
        today = [f"{row[7]} / {row[8]}", row[15], row[16], row[17], row[18], doc_number(row[13])] if row else ["no row"]
        tally.add(f"factorial mechanism, {reading} from the {branch}, {engine}", joined(documented), joined(today))


def accumulating_touch(cells):
    """What the factorial's prose says of the accumulating cells whose fingertips first touch
    after the release: their slide (mm/s) and touch time ranges, how many, how many touch in
    the grasp instead, how many touch before the step, the outer integrals' range."""
    accumulating = [c for c in cells if c["reading"] == "accumulate"]
    after = [c for c in accumulating if (c["first_collision_after_release_s"] or -1) > 0]
    span = lambda values, digits: f"{min(v for v in values if v is not None):.{digits}f}–{max(v for v in values if v is not None):.{digits}f}"
    return [span([c["inward_slide_mm_s"] for c in after], 0), span([c["first_collision_after_release_s"] for c in after], 2),
            str(len(after)), str(len(accumulating)), str(len(accumulating) - len(after)),
            str(sum(c["first_collision_after_step_s"] < 0 for c in after)), span([c["integral_share"] for c in after], 2)]


def best_cells(text, place, out, tally):
    """The best cells' whole Exp1 and Exp2 on fresh seeds, with the factorial's cell configurations."""
    rows = table_rows(text, "cell | Exp1")
    if not rows:
        return tally.missing("the best cells' Exp1 + Exp2", "its table")
    print("the best cells (`inhand sweep --exp E --preset paper --config configs/CELL.toml --sim mujoco --seed 30001`)")
    for cell, *documented in rows:
        name = cell.strip("`")
        results, within = [], []
        for exp in ("exp1", "exp2"):
            where = out / "best" / name / exp
            inhand("sweep", "--exp", exp, "--preset", "paper", "--config", str(place / "configs" / f"{name}.toml"),
                   "--sim", "mujoco", "--seed", "30001", "--jobs", "2", out=where)
            sweep = json.loads((where / "sweep.json").read_text())
            counts = {"failures": {}, "inaccurate": sum(level["inaccurate"] for level in sweep["levels"])}
            for level in sweep["levels"]:
                for kind, n in level["failures"].items():
                    counts["failures"][kind] = counts["failures"].get(kind, 0) + n
            rate = sweep["rate_all_runs"]
            results.append(f"{rate['successes']}/{rate['runs']} ({failure_words(counts)})")
            collided = [json.loads(p.read_text()) for p in where.glob("level-*/run-*/summary.json")]
            collided = [summary for summary in collided if summary["failure"] == "finger_collision"]
            within.append(f"{sum(summary['final_error_ratio'] <= 0.2 for summary in collided)} of {len(collided)}")
        tally.add(f"best cell {name}", joined(documented), joined(results + [" and ".join(within)]))


# ---- the sensor models ----

SENSOR_COLUMNS = ("ideal", "biotac", "uskin", "realistic")


def sensor_tables(out, tally):
    """docs/sensors.md's two tables of the nine default episodes under each sensor model."""
    page = (REPO / "docs" / "sensors.md").read_text()
    starts = {"rapier": page.find("rapier3d:\n"), "mujoco": page.find("MuJoCo (`--sim mujoco`):")}
    if min(starts.values()) < 0:
        return tally.missing("the sensor models' episodes", "docs/sensors.md's two tables")
    print("the sensor models (`inhand run --sensor S [--sim mujoco] --object O --motion M --seed 1`, docs/sensors.md)")
    worst, held, total = 0.0, 0, 0
    for sim, start in starts.items():
        for obj, motion, *cells in table_rows(page[start:], "object"):
            today = []
            for sensor, cell in zip(SENSOR_COLUMNS, cells):
                args = ["--sim", sim, "--object", obj, "--motion", motion, "--seed", "1"]
                args += [] if sensor == "ideal" else ["--sensor", sensor]
                s = run_summary(out / "sensors" / f"{sim}-{obj}-{motion}-{sensor}", *args)
                value = f"{s['max_tracking_error_ratio']:.3f} / {s['final_error_ratio']:.3f}"
                if s["max_grip_n"] >= 2.05:  # above 2.0 N as printed: the late grip's 1.5 N and its margin
                    value += f" (grip {s['max_grip_n']:.1f} N)"
                today.append(value)
                if sensor != "ideal":
                    total += 1
                    held += s["success"] and s["max_tracking_error_ratio"] <= 0.2
                    worst = max(worst, s["max_tracking_error_ratio"])
            tally.add(f"sensors, {sim} {obj} {motion}", joined(cells), joined(today))
    return held, total, worst


def sensor_models(doc, out, tally, quick):
    text = " ".join(section(doc, "Sensor models").split())
    slow = re.search(r"\*\*all (\d+) slow-sensor default episodes hold\*\*.*?every maximum at or below ([0-9.]*[0-9])", text)
    seeds = re.search(r"Over the reporting seeds 11–20 under `--sensor realistic`: rapier (\d+) of (\d+), MuJoCo (\d+) of (\d+)", text)
    exps = re.search(r"\*\*Exp1 ([0-9.]+ \[[0-9.]+, [0-9.]+\]) and Exp2 ([0-9.]+ \[[0-9.]+, [0-9.]+\])\*\*", text)
    objects = re.search(r"\*\*([0-9.]+ \[[0-9.]+, [0-9.]+\]) for friction ≥ 0.4\*\* \((\d+) of (\d+)\)", text)
    timing = re.search(r"cost nothing: (\d+) of (\d+) at every level", text)
    paper_formula = re.search(r"as the paper counts it, ([0-9.]+) and ([0-9.]*[0-9])", text)
    heavy_held = re.search(r"(\d+) of the (\d+) of 150–300 g hold", text)
    if not (slow and seeds and exps and objects and timing and paper_formula and heavy_held):
        return tally.missing("the sensor models", "the sentences of its section")
    counted = sensor_tables(out, tally)
    if counted:
        held, total, worst = counted
        tally.add("sensors, slow-sensor episodes held; the largest maximum", f"{slow.group(1)}; {slow.group(2)}",
                  f"{held} of {total}; {worst:.3f}", same=held == total == int(slow.group(1))
                  and f"{worst:.3f}" == slow.group(2))
    if quick:
        return
    print("the realistic sensor on the reporting seeds 11–20 (`inhand run --sensor realistic --seed N`, nine episodes)")
    counts = {}
    for sim in ("rapier", "mujoco"):
        counts[sim] = 0
        for seed in range(11, 21):
            for obj in ("sphere", "cylinder", "box"):
                for motion in ("translate-y", "rotate-y", "figure-eight"):
                    s = run_summary(out / "sensor-seeds" / f"{sim}-{obj}-{motion}-{seed}", "--sim", sim, "--object", obj,
                                    "--motion", motion, "--sensor", "realistic", "--seed", str(seed))
                    counts[sim] += s["success"] and s["max_tracking_error_ratio"] <= 0.2
    tally.add("sensors, seeds 11–20 realistic, held: rapier; MuJoCo", f"{seeds.group(1)} of {seeds.group(2)}; "
              f"{seeds.group(3)} of {seeds.group(4)}", f"{counts['rapier']} of 90; {counts['mujoco']} of 90")
    print("the experiments on the realistic timing (`inhand sweep --exp E --sensor realistic --seed 1000`)")
    for k, (exp, documented) in enumerate((("exp1", exps.group(1)), ("exp2", exps.group(2)))):
        inhand("sweep", "--exp", exp, "--sensor", "realistic", "--seed", "1000", "--jobs", "2", out=out / f"sensor-{exp}")
        sweep = json.loads((out / f"sensor-{exp}" / "sweep.json").read_text())
        rate, paper = sweep["rate_all_runs"], sweep["paper_rate"]
        tally.add(f"sensors, {exp.capitalize()} realistic over all runs; the paper's formula",
                  f"{documented}; {paper_formula.group(k + 1)}",
                  f"{rate['rate']:.2f} [{rate['ci95'][0]:.2f}, {rate['ci95'][1]:.2f}]; {paper['rate']:.2f}")
    print("the object benchmark on the realistic sensor (`inhand bench objects --n 200 --sensor realistic --seed 1000`)")
    place = out / "sensor-objects"
    inhand("bench", "objects", "--n", "200", "--sensor", "realistic", "--seed", "1000", "--jobs", "2", out=place)
    rates = json.loads((place / "objects.json").read_text())["rates"]
    rate, heaviest = rates["friction_from_0_4"], band(rates, "by_mass_g", "150–300")
    tally.add("sensors, objects with friction ≥ 0.4; 150–300 g held",
              f"{objects.group(1)} ({objects.group(2)} of {objects.group(3)}); {heavy_held.group(1)} of {heavy_held.group(2)}",
              f"{rate_cell(rate)} ({rate['successes']} of {rate['runs']}); {heaviest['successes']} of {heaviest['runs']}")
    print("the sensors' timing (`inhand sweep --exp E --seed 1000`, five sweeps)")
    for exp in ("tactile-rate", "tactile-latency", "pose-rate", "pose-latency", "dropout"):
        inhand("sweep", "--exp", exp, "--seed", "1000", "--jobs", "2", out=out / f"timing-{exp}")
        levels = json.loads((out / f"timing-{exp}" / "sweep.json").read_text())["levels"]
        tally.add(f"sensors' timing, {exp}: successes at every level", f"{timing.group(1)} of {timing.group(2)}",
                  f"{sum(l['successes'] for l in levels)} of {sum(l['runs'] for l in levels)}",
                  same=all(l["successes"] == l["runs"] for l in levels)
                  and sum(l["runs"] for l in levels) == int(timing.group(2)))


# ---- performance: ratios and counts, as the document states them ----

def within_ratio(documented, today):
    return documented / RATIO_TOLERANCE <= today <= documented * RATIO_TOLERANCE


def within_range(documented, today):
    """A range the document states ("a–b", or one value), widened by the ratio tolerance for the machine's load."""
    bounds = [float(x.replace(" ", "")) for x in documented.split("–")]
    low, high = bounds[0], bounds[-1]
    return low / RATIO_TOLERANCE <= today <= high * RATIO_TOLERANCE


Loop = collections.namedtuple("Loop", "seconds cycles_per_s cycle_us step_us")


def loop_figures(log_path):
    """The loop's figures from a log's state stamps: first to last state, its rate, one cycle's
    and the step's p50."""
    from bridge_pybullet.log import read_log  # numpy, from the bridge's environment

    header = read_log(log_path).state["header"]
    sent, received = header["send_time_ns"].astype("int64"), header["recv_time_ns"].astype("int64")
    steps = [s - r for s, r in zip(sent, received) if r > 0 and s > r]
    cycle = statistics.median(int(d) for d in (sent[1:] - sent[:-1]))
    seconds = (sent[-1] - sent[0]) * 1e-9
    return Loop(seconds, (len(sent) - 1) / seconds, cycle * 1e-3, statistics.median(steps) * 1e-3)


def speed(doc, out, tally):
    rows = table_rows(section(doc, "MuJoCo in Rust"), "")
    documented = {r[0]: r for r in rows}
    wall = next((r for r in rows if r[0].startswith("the default episode, wall")), None)
    if wall is None:
        return tally.missing("rapier ÷ MuJoCo, the default episode's wall time", "its row")
    print(f"speed (the default episode, start-up included, {SPEED_RUNS} alternated runs each, medians)")
    walls = {"rapier": [], "mujoco": []}
    loops = {"rapier": [], "mujoco": []}
    for k in range(SPEED_RUNS):
        for sim in walls:
            start = time.perf_counter()
            inhand("run", "--sim", sim, out=out / "speed" / f"{sim}-{k}", timed=True)
            walls[sim].append(time.perf_counter() - start)
            loops[sim].append(loop_figures(out / "speed" / f"{sim}-{k}" / "episode.log"))
    ratio = statistics.median(walls["rapier"]) / statistics.median(walls["mujoco"])
    tally.add("rapier ÷ MuJoCo, the default episode's wall time", wall[3], f"{ratio:.1f}",
              same=within_ratio(float(wall[3]), ratio))
    median = lambda sim, field: statistics.median(getattr(f, field) for f in loops[sim])
    rest = lambda sim: median(sim, "cycle_us") - median(sim, "step_us")
    for label, today in (("its loop (first to last state)", median("rapier", "seconds") / median("mujoco", "seconds")),
                         ("one cycle, p50", median("rapier", "cycle_us") / median("mujoco", "cycle_us")),
                         ("the simulator's step in the loop, p50", median("rapier", "step_us") / median("mujoco", "step_us")),
                         ("the rest of the cycle (hops, noise injector, controller)", rest("rapier") / rest("mujoco"))):
        row = documented.get(label)
        if row is None:
            tally.missing(f"rapier ÷ MuJoCo, {label}", "its row")
            continue
        tally.add(f"rapier ÷ MuJoCo, {label}", row[3], f"{today:.1f}", same=within_ratio(float(row[3]), today))
    studies = [("`inhand sweep --exp exp1 --seed 20001 --jobs 2` (100 episodes)",
                ["sweep", "--exp", "exp1", "--seed", "20001", "--jobs", "2"], "sweep.json"),
               ("`inhand bench objects --n 100 --seed 7000 --jobs 2`",
                ["bench", "objects", "--n", "100", "--seed", "7000", "--jobs", "2"], "objects.json")]
    held = {}
    for label, args, result in studies:
        seconds = {}
        for sim in ("rapier", "mujoco"):
            place = out / "speed" / f"{args[0]}-{sim}"
            start = time.perf_counter()
            inhand(*args, "--sim", sim, out=place, timed=True)
            seconds[sim] = time.perf_counter() - start
            report = json.loads((place / result).read_text())
            held[(args[0], sim)] = report["rate_all_runs" if result == "sweep.json" else "rates"]
        row = documented.get(label)
        today = seconds["rapier"] / seconds["mujoco"]
        if row is None:
            tally.missing(f"rapier ÷ MuJoCo, {label}", "its row")
        else:
            tally.add(f"rapier ÷ MuJoCo, {args[0]} {args[1]}", row[3], f"{today:.1f}", same=within_ratio(float(row[3]), today))
    outcomes = re.search(r"Exp1 (\d+) of (\d+) \(rapier (\d+)\), the benchmark's objects along the axis (\d+) of (\d+) "
                         r"\(rapier (\d+)\)", " ".join(section(doc, "MuJoCo in Rust").split()))
    if not outcomes:
        return tally.missing("MuJoCo's outcomes of the sweep and the benchmark", "their sentence")
    count = lambda kind, sim: (held[kind, sim] if kind == "sweep" else held[kind, sim]["overall"])["successes"]
    tally.add("MuJoCo's Exp1 (rapier's); its objects (rapier's)",
              f"{outcomes.group(1)} ({outcomes.group(3)}); {outcomes.group(4)} ({outcomes.group(6)})",
              f"{count('sweep', 'mujoco')} ({count('sweep', 'rapier')}); {count('bench', 'mujoco')} ({count('bench', 'rapier')})")


def syscalls(doc, out, tally):
    text = " ".join(section(doc, "MuJoCo in Rust").split())
    match = re.search(r"system calls per cycle ([0-9.]+) on MuJoCo and ([0-9.]+) on rapier", text)
    if not match:
        return tally.missing("system calls per cycle", "their sentence")
    print("system calls per cycle (`strace -f -c inhand run --sim S`, start-up included)")
    for sim, documented in (("mujoco", match.group(1)), ("rapier", match.group(2))):
        counts = out / "strace" / f"{sim}.txt"
        counts.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run(["strace", "-f", "-c", "-o", str(counts), str(INHAND), "run", "--sim", sim, "--out",
                        str(out / "strace" / sim)], capture_output=True, check=True, cwd=REPO)
        total = int(counts.read_text().strip().splitlines()[-1].split()[3])
        cycles = json.loads((out / "strace" / sim / "summary.json").read_text())["cycles"]
        # Who sleeps and who is preempted varies from run to run: a count within a tenth is as documented.
        tally.add(f"system calls per cycle, {sim}", documented, f"{total / cycles:.2f}",
                  same=abs(total / cycles - float(documented)) <= 0.1 * float(documented))


def episode_bench(doc, out, tally):
    text = section(doc, "The episode benchmark")
    rows = {r[0].strip("`").split("`")[0]: r for r in table_rows(text, "placement")}
    calls = re.search(r"System calls: \*\*([0-9.]+) per cycle\*\*", text)
    if not ({"core", "free"} <= rows.keys() and calls):
        return tally.missing("the episode benchmark", "its table and its system calls")
    print("the episode benchmark (`inhand bench episode --runs 10 --syscalls`)")
    inhand("bench", "episode", "--runs", "10", "--syscalls", out=out / "bench-episode", timed=True)
    report = json.loads((out / "bench-episode" / "bench-episode.json").read_text())
    today = {p["placement"]: p for p in report["placements"]}
    seconds = lambda cell: float(cell.strip("*").split(" s")[0])
    documented = seconds(rows["free"][1]) / seconds(rows["core"][1])
    ratio = today["free"]["wall_s_median"] / today["core"]["wall_s_median"]
    tally.add("episode benchmark, wall p50 free ÷ core", f"{documented:.2f}", f"{ratio:.2f}", same=within_ratio(documented, ratio))
    switches = float(rows["core"][2].strip("*"))
    got = today["core"]["context_switches_per_cycle"]
    tally.add("episode benchmark, context switches per cycle (core)", f"{switches:.2f}", f"{got:.2f}",
              same=abs(got - switches) <= 0.1 * switches)
    per_cycle = report["syscalls_per_cycle"]
    tally.add("episode benchmark, system calls per cycle", calls.group(1), f"{per_cycle:.2f}",
              same=abs(per_cycle - float(calls.group(1))) <= 0.1 * float(calls.group(1)))


def latency(doc, out, tally):
    rows = table_rows(section(doc, "Latency"), "")
    row = next((r for r in rows if r[0].startswith("**slowest hop")), None)
    if row is None:
        return tally.missing("the hop ratio", "its row")
    print("latency (`inhand bench latency`, 20 000 cycles, five runs)")
    ratios = []
    for k in range(5):
        inhand("bench", "latency", out=out / "latency" / str(k), timed=True)
        ratios.append(json.loads((out / "latency" / str(k) / "latency.json").read_text())["hop_ratio_p50"])
    documented = float(row[1].split("**")[1])
    today = statistics.median(ratios)
    tally.add("slowest hop ÷ half the raw round trip, p50, median of five", f"{documented:.2f}", f"{today:.2f}",
              same=within_ratio(documented, today))


def realtime(doc, out, tally):
    text = " ".join(section(doc, "Other figures").split())
    match = re.search(r"four runs: deadline misses at most (\d+), step jitter p50 ([0-9–]+) µs, .*?every run succeeded "
                      r"\(max tracking error ([0-9.]+)(?:–([0-9.]+))?\)", text)
    if not match:
        return tally.missing("real time", "its sentence")
    print("real time (`inhand run --realtime --motion figure-eight` with `[timing] figure_eight_s = 8.5`, four runs)")
    config = out / "realtime" / "figure-eight-8.5s.toml"
    config.parent.mkdir(parents=True, exist_ok=True)
    config.write_text("[timing]\nfigure_eight_s = 8.5\n")
    runs = []
    for k in range(4):
        runs.append(run_summary(out / "realtime" / str(k), "--realtime", "--motion", "figure-eight", "--config", str(config)))
    errors = [s["max_tracking_error_ratio"] for s in runs]
    low, high = float(match.group(3)), float(match.group(4) or match.group(3))
    # Real time is not lockstep: a run's error varies a little with its timing.
    tally.add("real time: runs succeeded; max tracking error", f"4 of 4; {low:.3f}–{high:.3f}",
              f"{sum(s['success'] for s in runs)} of 4; {min(errors):.3f}–{max(errors):.3f}",
              same=all(s["success"] for s in runs) and low - 0.01 <= min(errors) and max(errors) <= high + 0.01)
    misses = [s["realtime"]["deadline_misses"] for s in runs]
    jitter = statistics.median(s["realtime"]["jitter_p50_us"] for s in runs)
    # Most misses are the machine's (an idle 1 kHz loop misses up to 13 ticks in 10 s here):
    # up to 1 % of the steps is as documented.
    tally.add("real time: deadline misses (at most); step jitter p50", f"{match.group(1)}; {match.group(2)} µs",
              f"{max(misses)}; {jitter:.0f} µs",
              same=max(misses) <= max(int(match.group(1)) * RATIO_TOLERANCE, 100) and within_range(match.group(2), jitter))


def bridge(doc, out, tally):
    """The Python bridge's step alone against its loop in a run, and the step-alone table rows."""
    rows = {r[0]: r for r in table_rows(section(doc, "Other figures"), "what")}
    share = re.search(r"\*\*([0-9]+(?:–[0-9]+)?) % of the step-alone rate\*\*", " ".join(section(doc, "The PyBullet bridge").split()))
    steps = {"pybullet": rows.get("one PyBullet bridge step (servos, Bullet's 3 substeps, sensing; no IPC)"),
             "mujoco-py": rows.get("one MuJoCo bridge step")}
    if not (share and all(steps.values())):
        return tally.missing("the bridge's step", "its rows and its share of the step-alone rate")
    print("the bridge (`python -m bridge_pybullet.bench --sim S`, and the cylinder's translate-y on PyBullet, alternated)")
    python = REPO / "bridge-pybullet" / ".venv" / "bin" / "python"
    alone, loops = {"pybullet": [], "mujoco-py": []}, []
    for k in range(3):
        for sim in alone:
            done = subprocess.run([str(python), "-m", "bridge_pybullet.bench", "--sim", sim, "--json", "--inhand", str(INHAND)],
                                  capture_output=True, text=True, cwd=REPO / "bridge-pybullet", check=True)
            alone[sim].append(json.loads(done.stdout.strip().splitlines()[-1]))
        place = out / "bridge" / str(k)
        inhand("run", "--sim", "pybullet", "--object", "cylinder", "--motion", "translate-y", out=place, timed=True)
        loops.append(loop_figures(place / "episode.log").cycles_per_s)
    for sim, row in steps.items():
        whole = [r["step_p50_us"] for run in alone[sim] for r in run.values()]
        physics = [r["physics_only_p50_us"] for run in alone[sim] for r in run.values()]
        documented = re.match(r"\*{0,2}([0-9]+–[0-9]+) µs\*{0,2} \(`[a-zA-Z_]+` alone ([0-9]+–[0-9]+) µs\)|"
                              r"([0-9]+–[0-9]+) µs \(`[a-zA-Z_]+` ([0-9]+–[0-9]+) µs\)", row[1])
        step_range, physics_range = [g for g in documented.groups() if g] if documented else (row[1], "")
        today = f"{min(whole):.0f}–{max(whole):.0f} µs; {min(physics):.0f}–{max(physics):.0f} µs"
        tally.add(f"the {sim} bridge's step alone; its physics", f"{step_range} µs; {physics_range} µs", today,
                  same=bool(documented) and within_range(step_range, min(whole)) and within_range(step_range, max(whole))
                  and within_range(physics_range, min(physics)) and within_range(physics_range, max(physics)))
    cylinder = [run["cylinder"]["step_p50_us"] for run in alone["pybullet"]]
    ratio = statistics.median(loops) / (1e6 / statistics.median(cylinder)) * 100
    tally.add("PyBullet's loop rate ÷ its step-alone rate (cylinder)", f"{share.group(1)} %", f"{ratio:.0f} %",
              same=within_range(share.group(1), ratio))


def loop_rates(doc, out, tally):
    """The three-engine run's loop rates and steps, against the ranges the document states."""
    rows = table_rows(section(doc, "Three engines"), "host")
    path = out / "crossval" / "crossval.json"
    if not rows or not path.is_file():
        return tally.missing("the engines' loop rates", "their table or the crossval run")
    runs = [r for e in json.loads(path.read_text())["episodes"] for r in e["runs"]]
    hosts = {"MuJoCo in Rust": "mujoco", "rapier": "rapier", "MuJoCo in Python": "mujoco-py", "PyBullet": "pybullet"}
    for host, rate, step in rows:
        engine = next((v for k, v in hosts.items() if host.startswith(k)), None)
        mine = [r for r in runs if r["engine"] == engine and r["cycles_per_s"]]
        if not mine:
            tally.missing(f"loop rate, {host}", "its runs")
            continue
        cycles = statistics.median(r["cycles_per_s"] for r in mine)
        step_us = statistics.median(r["sim_step_p50_us"] for r in mine)
        tally.add(f"loop rate and step, {host.split(' (')[0]}", f"{rate}; {step}", f"{cycles:.0f}; {step_us:.0f} µs",
                  same=within_range(rate, cycles) and within_range(step.replace(" µs", ""), step_us))


def prune_logs(out):
    """Deletes the episode logs of the runs done (their directories marked), keeping their
    summaries: a run still going, another process's, keeps its logs."""
    for marker in out.rglob(DONE):
        for log in marker.parent.rglob("episode.log"):
            log.unlink(missing_ok=True)


# Each part of the document, in the order it is rerun: its name (for --only), whether --quick
# runs it, and what reruns it.
PARTS = [
    ("episodes", True, lambda doc, out, tally, quick: episodes(doc, out, tally)),
    ("mujoco", True, lambda doc, out, tally, quick: mujoco_translations(doc, out, tally)),
    ("reporting", True, lambda doc, out, tally, quick: reporting_sweeps(doc, out, tally)),
    ("crossval", True, lambda doc, out, tally, quick: (crossval(doc, out, tally), loop_rates(doc, out, tally))),
    ("gravity", True, lambda doc, out, tally, quick: gravity(doc, out, tally, ["along the axis"] if quick else list(GRAVITY))),
    ("speed", True, lambda doc, out, tally, quick: (speed(doc, out, tally), syscalls(doc, out, tally))),
    ("paper-planner", True, lambda doc, out, tally, quick: paper_sphere(doc, out, tally)),
    ("sensors", True, sensor_models),
    ("gravity-realistic", False, lambda doc, out, tally, quick: gravity_realistic(doc, out, tally)),
    ("evaluation", False, lambda doc, out, tally, quick: evaluation(doc, out, tally)),
    ("ablation", False, lambda doc, out, tally, quick: (ablation(doc, out, tally), planner_map(doc, out, tally))),
    ("sensitivity", False, lambda doc, out, tally, quick: sensitivity(doc, out, tally)),
    ("factorial", False, lambda doc, out, tally, quick: factorial(doc, out, tally)),
    ("performance", False, lambda doc, out, tally, quick: (episode_bench(doc, out, tally), latency(doc, out, tally),
                                                           realtime(doc, out, tally), bridge(doc, out, tally))),
]


def main():
    p = argparse.ArgumentParser(prog="reproduce", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true",
                   help="the parts marked quick (about 5 minutes on two cores; the whole run about 40)")
    p.add_argument("--only", help=f"these parts, comma-separated: {', '.join(name for name, _, _ in PARTS)}")
    p.add_argument("--out", default=str(REPO / "runs" / "reproduce"))
    p.add_argument("--keep-logs", action="store_true", help="keep every run's episode log (the whole run writes "
                   "about 30 GB of them; by default they are deleted after each part, the summaries kept)")
    p.add_argument("--reuse", action="store_true", help="compare the runs already in --out instead of rerunning them "
                   "(not the timed ones): after an interrupted run, or after the document was corrected")
    args = p.parse_args()
    global REUSE
    REUSE = args.reuse
    if not INHAND.is_file():
        raise SystemExit(f"reproduce: no {INHAND}: build it first (bash scripts/reproduce.sh does)")
    names = [name for name, _, _ in PARTS]
    only = args.only.split(",") if args.only else None
    unknown = [name for name in only or [] if name not in names]
    if unknown:
        raise SystemExit(f"reproduce: --only {','.join(unknown)}: not a part (the parts: {', '.join(names)})")
    out = pathlib.Path(args.out)
    doc = RESULTS.read_text()
    tally = Tally()
    started = time.monotonic()
    for name, quick, rerun in PARTS:
        if (only and name in only) or (not only and (quick or not args.quick)):
            rerun(doc, out, tally, args.quick)
            if not args.keep_logs:
                prune_logs(out)
    print(f"({time.monotonic() - started:.0f} s)")
    print(f"{sum(tally.rows)} of {len(tally.rows)} figures as documented")
    sys.exit(0 if all(tally.rows) else 1)


if __name__ == "__main__":
    main()
