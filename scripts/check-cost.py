#!/usr/bin/env python3
"""Check `qgail reproduce --plan`'s cost estimates against a measured sample of its jobs.

    python3 scripts/check-cost.py QGAIL_BIN FIGURE [--seeds 0..0] [--appendix-seeds 0..0]
        [--every K] [--offset I] [--jobs 2] [--out DIR] [--experts-dir DIR] [--finished-only]

Takes the job lines of `QGAIL_BIN reproduce FIGURE --plan` (each ends in a comment with its
estimated CPU seconds), runs every K-th of them from the I-th, `--jobs` at a time with one
thread each (as `qgail reproduce --jobs N` runs them), and prints each sampled job's estimate
beside its measured CPU seconds (`wall_seconds` in its `summary.json`), then the sample's
totals and their ratio. A job whose run folder already holds a summary is measured as it is
and not run again, so the check can be re-read.

Use tuning seeds (0–99) only: a sealed study's reporting seeds are run once, by the study.
`--finished-only` runs nothing: it reads the jobs of the plan that already have a summary in
`--out` (e.g. a study in progress, on its own seeds) and adds a table per preset.
"""

import argparse
import json
import os
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path


def plan(args):
    cmd = [args.binary, "reproduce", args.figure, "--plan", "--seeds", args.seeds,
           "--appendix-seeds", args.appendix_seeds, "--jobs", str(args.jobs),
           "--out", str(args.out)]
    p = subprocess.run(cmd, check=True, capture_output=True, text=True)
    jobs = []
    for line in p.stdout.splitlines():
        m = re.search(r"--run-dir (\S+).*# ~([0-9]+) s$", line)
        if not m:
            sys.exit(f"check-cost: a plan line without its estimate: {line}")
        jobs.append((line, Path(m.group(1)), float(m.group(2))))
    return jobs


def summary_seconds(run_dir):
    try:
        with open(run_dir / "summary.json") as f:
            return json.load(f)["wall_seconds"]
    except (OSError, KeyError, ValueError):
        return None


def run(job, env):
    line, run_dir, _ = job
    if summary_seconds(run_dir) is None:
        subprocess.run(line, shell=True, check=True, env=env, stdout=subprocess.DEVNULL)
    return summary_seconds(run_dir)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("binary")
    ap.add_argument("figure")
    ap.add_argument("--seeds", default="0..0")
    ap.add_argument("--appendix-seeds", default="0..0")
    ap.add_argument("--every", type=int, default=1)
    ap.add_argument("--offset", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("study-cost-check"))
    ap.add_argument("--experts-dir")
    ap.add_argument("--finished-only", action="store_true")
    args = ap.parse_args()
    if args.finished_only:
        return finished_only(args)
    if any(int(s) >= 100 for s in re.findall(r"\d+", args.seeds + " " + args.appendix_seeds)):
        sys.exit("check-cost: use tuning seeds (0–99); reporting seeds are the study's own")

    jobs = plan(args)
    sample = jobs[args.offset::max(args.every, 1)]
    print(f"{args.figure}: {len(sample)} of {len(jobs)} jobs, estimated "
          f"{sum(j[2] for j in sample):.0f} CPU s", flush=True)
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    if args.experts_dir:
        env["QGAIL_EXPERTS"] = args.experts_dir
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        measured = list(pool.map(lambda j: run(j, env), sample))

    print("| job | estimated s | measured s | measured / estimated |")
    print("|---|---|---|---|")
    for (_, run_dir, est), m in zip(sample, measured):
        print(f"| {run_dir.name} | {est:.0f} | {m:.1f} | {m / est:.2f} |")
    e, m = sum(j[2] for j in sample), sum(measured)
    print(f"| **{len(sample)} jobs** | {e:.0f} | {m:.0f} | {m / e:.2f} |")


def finished_only(args):
    """The plan's finished jobs in `--out`, estimated against measured, in total and per preset."""
    rows = [(run_dir, est, summary_seconds(run_dir)) for _, run_dir, est in plan(args)]
    done = [(d, e, m) for d, e, m in rows if m is not None]
    print(f"{args.figure}: {len(done)} of {len(rows)} jobs finished in {args.out}")
    by = {}
    for d, e, m in done:
        key = d.name.split("__")[0]
        t = by.setdefault(key, [0, 0.0, 0.0])
        t[0] += 1
        t[1] += e
        t[2] += m
    print("| preset | jobs | estimated s | measured s | measured / estimated |")
    print("|---|---|---|---|---|")
    for key, (n, e, m) in sorted(by.items()):
        ratio = f"{m / e:.2f}" if e > 0 else "—"
        print(f"| {key} | {n} | {e:.0f} | {m:.0f} | {ratio} |")
    e, m = sum(x[1] for x in done), sum(x[2] for x in done)
    if e > 0:
        print(f"| **all** | {len(done)} | {e:.0f} | {m:.0f} | {m / e:.2f} |")


if __name__ == "__main__":
    main()
