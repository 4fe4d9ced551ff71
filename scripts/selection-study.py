#!/usr/bin/env python3
"""Compare the model-selection rules of `select` on finished runs, from their metrics.csv.

For every run folder OUT/runs/<preset>__<variant>__s<seed>, each rule picks one periodic
evaluation by its own column (`last`: the final one; `expert-nll`: lowest expert_nll;
`expert-action`: lowest expert_mode_err; `expert-states`: lowest expert_state_dist), and the
table shows the score logged at that evaluation (eval_return, or the QFI for the sensor),
mean and minimum over seeds. Those are the periodic evaluations' figures (`eval_episodes`
episodes, 1 for the deterministic sensor), a proxy for the final 100-episode evaluation that
summary.json holds for the rule the run was trained with. Training does not depend on the
rule, so one set of runs measures all of them.

    python3 scripts/selection-study.py OUT [SELECT_FROM]

SELECT_FROM (default 0) is the `select_from` key: only the evaluations after iteration
SELECT_FROM × (the run's last iteration) are candidates (`last` is unaffected).
"""
import collections
import csv
import glob
import math
import statistics
import sys

RULES = [("last", None), ("expert-nll", "expert_nll"), ("expert-action", "expert_mode_err"),
         ("expert-states", "expert_state_dist")]


def pick(rows, col):
    if col is None:
        return rows[-1]
    ok = [r for r in rows if math.isfinite(float(r[col]))]
    return min(ok, key=lambda r: float(r[col])) if ok else rows[-1]


def main(out, select_from=0.0):
    table = collections.defaultdict(lambda: collections.defaultdict(list))
    for path in sorted(glob.glob(f"{out}/runs/*/metrics.csv")):
        name = path.split("/")[-2]
        preset = name.rsplit("__s", 1)[0].replace("__preset", "")
        rows = [r for r in csv.DictReader(open(path)) if r.get("expert_state_dist", "nan") != "nan"]
        if not rows:
            continue
        sensor = preset.startswith("sensor")
        n = int(rows[-1]["iteration"])
        late = [r for r in rows if int(r["iteration"]) > select_from * n]
        for rule, col in RULES:
            r = pick(rows if col is None else late, col)
            table[preset][rule].append(float(r["qfi"] if sensor else r["eval_return"]))
    print("| preset | seeds | " + " | ".join(r for r, _ in RULES) + " |")
    print("|---|---|" + "---|" * len(RULES))
    for preset in sorted(table):
        cells = []
        for rule, _ in RULES:
            v = table[preset][rule]
            d = 3 if abs(v[0]) < 20 else 1
            cells.append(f"{statistics.mean(v):.{d}f} (min {min(v):.{d}f})")
        print(f"| {preset} | {len(table[preset]['last'])} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "study-tune",
         float(sys.argv[2]) if len(sys.argv) > 2 else 0.0)
