#!/usr/bin/env bash
# Every preset at its fixed budget on the given seeds (default: the tuning seeds 0-4), one run
# at a time, single-threaded, into OUT/runs/<preset>__preset__s<seed> (the run-folder names of
# `qgail reproduce`, so `qgail reproduce claims --seeds 0..4 --collect OUT` reads them).
# Finished runs are skipped and interrupted ones resumed, so the script can be re-run.
# Then print one line per preset: every seed's final return (final QFI for the sensor) of the
# reported policy, and for presets that select a policy (`select = "expert-nll"`) its
# iteration and the last policy's figures beside it.
#
#   bash scripts/presets-seeds.sh [OUT=study-tune] [SEEDS="0 1 2 3 4"]
#
# SEEDS "-" trains nothing and only prints the table of the runs already in OUT.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-study-tune}
seeds=${2:-0 1 2 3 4}
[ "$seeds" = "-" ] && seeds=""
exe=${QGAIL:-target/release/qgail}
[ -x "$exe" ] || cargo build --release --bin qgail
export RAYON_NUM_THREADS=1
mkdir -p "$out/logs"
for s in $seeds; do
  for f in configs/*.toml; do
    p=$(basename "$f" .toml)
    id=${p}__preset__s$s
    [ -f "$out/runs/$id/summary.json" ] && continue
    "$exe" train --config "$f" --seed "$s" --run-dir "$out/runs/$id" --quiet > "$out/logs/$id.log" 2>&1 ||
      { echo "$id failed: $(tail -1 "$out/logs/$id.log")"; exit 1; }
    echo "$id: $(tail -1 "$out/logs/$id.log")"
  done
done
python3 - "$out" <<'PY'
import collections, glob, json, statistics, sys
runs = collections.defaultdict(dict)
last = collections.defaultdict(dict)
def score(s):
    return s["final_qfi"] if s.get("final_qfi") is not None else s["mean_return"]
for f in glob.glob(f"{sys.argv[1]}/runs/*__preset__s*/summary.json"):
    name = f.split("/")[-2]
    preset, _, seed = name.split("__")
    s = json.load(open(f))
    runs[preset][int(seed[1:])] = (score(s), s.get("selected", {}).get("iteration"))
    last[preset][int(seed[1:])] = score(s["last_policy"]) if s.get("last_policy") else score(s)
for p in sorted(runs):
    v = [runs[p][k][0] for k in sorted(runs[p])]
    d = 3 if abs(v[0]) < 20 else 2
    line = " / ".join(f"{x:.{d}f}" for x in v) + f", mean {statistics.mean(v):.{d}f}, min {min(v):.{d}f}"
    its = [runs[p][k][1] for k in sorted(runs[p])]
    if any(i is not None for i in its):
        w = [last[p][k] for k in sorted(last[p])]
        line += (" (selected policies, iterations " + "/".join(str(i) for i in its)
                 + "; last policies " + " / ".join(f"{x:.{d}f}" for x in w)
                 + f", mean {statistics.mean(w):.{d}f})")
    print(f"{p}: {line}")
PY
