#!/usr/bin/env python3
"""Time two qgail binaries on the presets at their fixed budgets, alternated, one thread each.

    python3 scripts/bench-presets.py OLD_BIN NEW_BIN [--seeds 0 1 2 3 4] [--repeats 1]
        [--jobs 2] [--experts-dir DIR] [--csv runs.csv] [PRESET...]
    python3 scripts/bench-presets.py --table runs.csv


For every repeat, seed and preset, OLD and NEW train `qgail train --config P --seed S --quiet`
(RAYON_NUM_THREADS=1) one after the other, the order swapped on every other pair so that a
slow spell of the machine hits both. Both share one experts cache, so they imitate the same
demonstrations. With `--jobs 2` two such pairs run at a time (one per core).

Prints a Markdown table per preset: the median wall seconds of each binary, the ratio of the
medians (OLD / NEW), the median and range of the per-pair ratios (a pair is one seed and
repeat: the same work for both binaries, timed back to back, so its ratio is less exposed to
the machine's speed drifting than the ratio of medians over different seeds), then each
binary's final score (the
reported policy's mean return, or the final QFI for the sensor) over the seeds: mean, sample
standard deviation, and whether NEW's mean lies within OLD's mean ± one standard deviation
(the seed spread). `--csv` keeps one row per run; `--table CSV` prints the table of such a
file again without running anything.
"""

import argparse
import csv
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

PRESETS = [
    "cartpole_qgail", "cartpole_gail", "acrobot_qgail", "acrobot_gail", "mountaincar_qgail",
    "mountaincar_gail", "sensor_dephasing_qgail", "sensor_dephasing_gail",
    "sensor_emission_qgail", "sensor_emission_gail",
]


def score(summary):
    if summary.get("final_qfi") is not None:
        return summary["final_qfi"]
    return summary["mean_return"]


def train(binary, preset, seed, experts, scratch, extra=()):
    run_dir = Path(tempfile.mkdtemp(dir=scratch)) / "run"
    cmd = [binary, "train", "--config", preset, "--seed", str(seed), "--quiet",
           "--run-dir", str(run_dir), "--experts-dir", str(experts), *extra]
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=env)
    wall = time.perf_counter() - t0
    with open(run_dir / "summary.json") as f:
        s = json.load(f)
    return wall, score(s)


def pair(job):
    (old, new), preset, seed, rep, flip, experts, scratch = job
    order = [("old", old), ("new", new)]
    if flip:
        order.reverse()
    rows = []
    for name, binary in order:
        wall, sc = train(binary, preset, seed, experts, scratch)
        rows.append({"preset": preset, "seed": seed, "repeat": rep, "binary": name,
                     "wall_s": round(wall, 3), "score": sc})
        print(f"{preset} seed {seed} repeat {rep}: {name} {wall:.1f} s, score {sc:.4g}",
              file=sys.stderr, flush=True)
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("old", nargs="?")
    ap.add_argument("new", nargs="?")
    ap.add_argument("presets", nargs="*", default=PRESETS)
    ap.add_argument("--seeds", nargs="+", type=int, default=[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--experts-dir", default=None)
    ap.add_argument("--csv", default=None)
    ap.add_argument("--table", default=None, metavar="CSV")
    a = ap.parse_args()
    if a.table:
        with open(a.table) as f:
            rows = [dict(r, seed=int(r["seed"]), repeat=int(r["repeat"]),
                         wall_s=float(r["wall_s"]), score=float(r["score"]))
                    for r in csv.DictReader(f)]
        present = {r["preset"] for r in rows}
        table(rows, [p for p in PRESETS if p in present] + sorted(present - set(PRESETS)))
        return
    if not (a.old and a.new):
        ap.error("OLD and NEW binaries are required (or --table CSV)")
    scratch = tempfile.mkdtemp(prefix="qgail-bench-")
    experts = a.experts_dir or str(Path(scratch) / "experts")
    # Record every missing expert once, before any timing (a one-iteration run), so that no
    # timed run pays for it.
    for p in a.presets:
        train(a.old, p, a.seeds[0], experts, scratch, ["--set", "iterations=1"])
    jobs, k = [], 0
    for rep in range(a.repeats):
        for seed in a.seeds:
            for p in a.presets:
                jobs.append(((a.old, a.new), p, seed, rep, k % 2 == 1, experts, scratch))
                k += 1
    with ThreadPoolExecutor(max_workers=a.jobs) as ex:
        rows = [r for rs in ex.map(pair, jobs) for r in rs]
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    table(rows, a.presets)


def table(rows, presets):
    print("| preset | old s (median) | new s (median) | old / new | per-pair median |"
          " per-pair range | old score mean ± sd | new score mean ± sd |"
          " new mean within old spread |")
    print("|---|---|---|---|---|---|---|---|---|")
    total = {"old": 0.0, "new": 0.0}
    for p in presets:
        mine = [r for r in rows if r["preset"] == p]
        t = {b: [r["wall_s"] for r in mine if r["binary"] == b] for b in ("old", "new")}
        s = {b: [r["score"] for r in mine if r["binary"] == b and r["repeat"] == 0]
             for b in ("old", "new")}
        pairs = {}
        for r in mine:
            pairs.setdefault((r["repeat"], r["seed"]), {})[r["binary"]] = r["wall_s"]
        ratios = [w["old"] / w["new"] for w in pairs.values()]
        med = {b: statistics.median(v) for b, v in t.items()}
        for b in total:
            total[b] += med[b]
        sd = {b: statistics.stdev(v) if len(v) > 1 else 0.0 for b, v in s.items()}
        mean = {b: statistics.fmean(v) for b, v in s.items()}
        within = abs(mean["new"] - mean["old"]) <= sd["old"]
        print(f"| {p} | {med['old']:.1f} | {med['new']:.1f} | {med['old'] / med['new']:.2f} |"
              f" {statistics.median(ratios):.2f} | {min(ratios):.2f}–{max(ratios):.2f} |"
              f" {mean['old']:.4g} ± {sd['old']:.3g} | {mean['new']:.4g} ± {sd['new']:.3g} |"
              f" {'yes' if within else 'no'} |")
    print(f"| all (sum of medians) | {total['old']:.1f} | {total['new']:.1f} |"
          f" {total['old'] / total['new']:.2f} | | | | | |")

if __name__ == "__main__":
    main()
