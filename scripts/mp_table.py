#!/usr/bin/env python3
"""Table of the two-parameter sensor presets over tuning seeds 0-4 against GRAPE.

Reads RUNS/mp-qgail-<seed>/summary.json and RUNS/mp-gail-<seed>/summary.json (written by the
commands in docs/results/multiparameter-sensing.md). Every "QFI" of a run on sensor-dephasing-mp
is the effective information F_W = 1/Tr(W F⁻¹), so the bound is its inverse and the ratio
GRAPE bound / run bound equals F_W(run) / F_W(GRAPE).

    python3 scripts/mp_table.py runs [GRAPE_BOUND]
"""

import json
import sys
from pathlib import Path

GRAPE_BOUND = 0.1437588284489766  # qgail sensor grape --noise dephasing --params omega,eta


def main():
    runs = Path(sys.argv[1] if len(sys.argv) > 1 else "runs")
    grape = float(sys.argv[2]) if len(sys.argv) > 2 else GRAPE_BOUND
    seeds = range(5)
    rows = {}
    for kind in ("qgail", "gail"):
        for s in seeds:
            d = json.loads((runs / f"mp-{kind}-{s}" / "summary.json").read_text())
            fw = d["final_qfi"]
            bc = (d.get("bc") or {}).get("eval_qfi")
            # A run that reports its last policy has no separate last_policy entry.
            last = (d.get("last_policy") or {}).get("final_qfi", fw)
            rows[(kind, s)] = (1.0 / fw, grape * fw, bc, last)
    print(f"GRAPE Tr(W F⁻¹) = {grape:.6f} (1/Tr = {1 / grape:.4f})\n")
    print("| seed | QGAIL Tr(W F⁻¹) | GRAPE / QGAIL | BC 1/Tr | last 1/Tr "
          "| GAIL Tr(W F⁻¹) | GRAPE / GAIL | BC 1/Tr | last 1/Tr |")
    print("|---|---|---|---|---|---|---|---|---|")
    fmt = lambda v: "" if v is None else f"{v:.4f}"
    for s in seeds:
        q, g = rows[("qgail", s)], rows[("gail", s)]
        print(f"| {s} | {q[0]:.6f} | {q[1]:.4f} | {fmt(q[2])} | {fmt(q[3])} "
              f"| {g[0]:.6f} | {g[1]:.4f} | {fmt(g[2])} | {fmt(g[3])} |")
    for name, f in (("mean", lambda v: sum(v) / len(v)), ("min ratio", min)):
        cells = []
        for kind in ("qgail", "gail"):
            b = [rows[(kind, s)][0] for s in seeds]
            r = [rows[(kind, s)][1] for s in seeds]
            if name == "mean":
                cells += [f"{f(b):.6f}", f"{f(r):.4f}", "", ""]
            else:
                worst = max(b)
                cells += [f"{worst:.6f} (worst)", f"{f(r):.4f}", "", ""]
        print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
