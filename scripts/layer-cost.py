#!/usr/bin/env python3
"""Measure the per-layer cost of the QGAIL presets, the numbers of `SECONDS_PER_LAYER` in
`src/reproduce/cost.rs`.

    python3 scripts/layer-cost.py BIN [--iterations 30] [--seeds 0 1] [--experts-dir DIR]
        [--csv layers.csv]

For each preset and its two depths below, BIN trains `--set policy.layers=L --set
iterations=K --set bc.epochs=0` (one thread) on each tuning seed, the seeds side by side (two
jobs, the condition of `qgail reproduce --jobs 2`). Prints each depth's median seconds per
iteration and the slope between the two depths: the extra seconds per iteration of one more
layer. Seeds of 100 and above are refused (they belong to reported studies).
"""

import argparse
import csv
import os
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

# (preset, shallow depth, deep depth): the depths `qgail reproduce appendix` runs.
DEPTHS = [
    ("sensor_dephasing_qgail", 4, 10),
    ("sensor_dephasing_cqc", 4, 10),
    ("acrobot_qgail", 2, 6),
    ("cartpole_qgail", 3, 8),
    ("mountaincar_qgail", 4, 5),
]


def run(job):
    binary, preset, layers, seed, iterations, experts, scratch = job
    run_dir = Path(tempfile.mkdtemp(dir=scratch)) / "run"
    cmd = [binary, "train", "--config", preset, "--seed", str(seed), "--quiet",
           "--run-dir", str(run_dir), "--experts-dir", str(experts),
           "--set", f"policy.layers={layers}", "--set", f"iterations={iterations}",
           "--set", "bc.epochs=0"]
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=env)
    per = (time.perf_counter() - t0) / iterations
    print(f"{preset} L={layers} seed {seed}: {per:.4f} s per iteration", file=sys.stderr,
          flush=True)
    return {"preset": preset, "layers": layers, "seed": seed, "s_per_iteration": round(per, 5)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("binary")
    ap.add_argument("--iterations", type=int, default=30)
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--experts-dir", default=None)
    ap.add_argument("--csv", default=None)
    a = ap.parse_args()
    if any(s >= 100 for s in a.seeds):
        sys.exit("layer-cost.py: tune and measure on seeds 0-99 only")
    scratch = tempfile.mkdtemp(prefix="qgail-layers-")
    experts = a.experts_dir or str(Path(scratch) / "experts")
    # Record every missing expert once, before any timing.
    for p, lo, _ in DEPTHS:
        run((a.binary, p, lo, a.seeds[0], 1, experts, scratch))
    jobs = [(a.binary, p, l, s, a.iterations, experts, scratch)
            for p, lo, hi in DEPTHS for l in (lo, hi) for s in a.seeds]
    with ThreadPoolExecutor(max_workers=a.jobs) as ex:
        rows = list(ex.map(run, jobs))
    if a.csv:
        with open(a.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    print("| preset | L | s per iteration | L | s per iteration | s per added layer |")
    print("|---|---|---|---|---|---|")
    for p, lo, hi in DEPTHS:
        med = {l: statistics.median(r["s_per_iteration"] for r in rows
                                    if r["preset"] == p and r["layers"] == l)
               for l in (lo, hi)}
        slope = (med[hi] - med[lo]) / (hi - lo)
        print(f"| {p} | {lo} | {med[lo]:.3f} | {hi} | {med[hi]:.3f} | {slope:.4f} |")


if __name__ == "__main__":
    main()
