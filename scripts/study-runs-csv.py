#!/usr/bin/env python3
"""One CSV row per finished run of a study folder (OUT/runs/<preset>__<variant>__s<seed>):
the reported score (final mean return over the final evaluation's episodes, final QFI for the
sensor), the policy it belongs to (`last` or `selected` and its iteration), the last policy's
score when another one is reported, steps to the preset's target and the job's wall seconds.

    python3 scripts/study-runs-csv.py OUT > runs.csv
"""
import csv
import glob
import json
import sys


def score(s):
    return s["final_qfi"] if s.get("final_qfi") is not None else s["mean_return"]


def main(out):
    w = csv.writer(sys.stdout)
    w.writerow(["job", "preset", "variant", "seed", "score", "checkpoint", "selected_iteration",
                "last_policy_score", "steps_to_target", "env_steps", "wall_seconds"])
    for f in sorted(glob.glob(f"{out}/runs/*/summary.json")):
        job = f.split("/")[-2]
        preset, variant, seed = job.split("__")
        s = json.load(open(f))
        last = s.get("last_policy")
        w.writerow([job, preset, variant, seed[1:], f"{score(s):.6g}", s.get("checkpoint", "last"),
                    (s.get("selected") or {}).get("iteration", ""),
                    f"{score(last):.6g}" if last else "", s.get("steps_to_target") or "",
                    s["env_steps"], f"{s['wall_seconds']:.1f}"])


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "study")
