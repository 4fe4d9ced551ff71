#!/usr/bin/env python3
"""Train the same presets with two qgail binaries and compare the run directories.

    python3 scripts/compare-runs.py OLD_BIN NEW_BIN [--iterations K] [--seed S] PRESET...

Both binaries train each preset with `--seed S --set iterations=K` into their own run
directory, sharing one experts cache (so each expert is recorded once, by OLD). Then
`config.toml` must be identical, and `metrics.csv` and `summary.json` identical apart from
the columns and keys that measure wall-clock time. Prints one line per preset and exits 1
if any differs. For checking that a change keeps the arithmetic (and so every result)
unchanged.
"""

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

TIMING_COLUMNS = {"collect_s", "disc_s", "update_s", "eval_s", "wall_s"}
TIMING_KEYS = {"wall_seconds", "seconds_to_target"}


def train(binary, preset, seed, iterations, run_dir, experts):
    cmd = [binary, "train", "--config", preset, "--seed", str(seed), "--quiet",
           "--set", f"iterations={iterations}", "--run-dir", str(run_dir),
           "--experts-dir", str(experts)]
    env = dict(os.environ, RAYON_NUM_THREADS=os.environ.get("RAYON_NUM_THREADS", "1"))
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=env)


def metrics(run_dir):
    with open(run_dir / "metrics.csv") as f:
        return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS}
                for r in csv.DictReader(f)]


def summary(run_dir):
    s = json.loads((run_dir / "summary.json").read_text())
    return {k: v for k, v in s.items() if k not in TIMING_KEYS}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("presets", nargs="+")
    ap.add_argument("--iterations", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--experts-dir", help="shared experts cache (default: a temporary one)")
    args = ap.parse_args()
    failed = 0
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        experts = Path(args.experts_dir) if args.experts_dir else tmp / "experts"
        for preset in args.presets:
            dirs = {}
            for name, binary in (("old", args.old), ("new", args.new)):
                dirs[name] = tmp / f"{preset}.{name}"
                train(binary, preset, args.seed, args.iterations, dirs[name], experts)
            old, new = dirs["old"], dirs["new"]
            same = {
                "config.toml": (old / "config.toml").read_text()
                == (new / "config.toml").read_text(),
                "metrics.csv": metrics(old) == metrics(new),
                "summary.json": summary(old) == summary(new),
            }
            rows = len(metrics(new))
            verdict = "identical" if all(same.values()) else "DIFFERENT: " + ", ".join(
                k for k, v in same.items() if not v)
            print(f"{preset}: {rows} iterations, {verdict}", flush=True)
            failed += not all(same.values())
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
