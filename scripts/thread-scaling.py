#!/usr/bin/env python3
"""Thread scaling of the circuit kernels: forward + VJP with 2 threads against one
thread pinned to each CPU, for the sizes of the simulator's speed targets (or the `N,L,BATCH` triples
given), in several passes over all sizes.

    python3 scripts/thread-scaling.py [path/to/qgail] [passes] [rounds] [N,L,BATCH ...]

Each measurement is `qgail bench circuit --scaling` (src/cli/scaling.rs): in one process,
every round times one thread pinned to each CPU, all threads pinned one per CPU, and the
1-thread pools at once (each running whole calls of its own, the ceiling the cores allow),
for ~50 ms each in rotated order, and the ratios are taken within the round. A pass measures
every size once (about 8 s per size at 30 rounds); the passes show how far the machine's
state moves between minutes.

Columns:
- "pass k": that pass's median ratio, 2-thread rate / the mean 1-thread rate (2.00: perfect),
  and in brackets that pass's ceiling.
- "median": the median of the passes.
- "ceiling": median over passes of the 1-thread pools run at once over the mean 1-thread rate;
  below 2.00 when the cores slow down when both are busy, however the kernel is written.
- "of the ceiling": median over passes of the 2-thread rate over that summed rate.

The last lines count the passes in which every size reached 1.8: all of them, and those in
which the machine gave two full cores (every size's ceiling at least 1.9; a lower ceiling means
another guest or the host took part of a core, which no kernel can make up for).

Run it on an otherwise idle machine: a second busy process takes one of the two cores and the
ratios measure the load, not the kernels.
"""
import json
import statistics
import subprocess
import sys

QGAIL = sys.argv[1] if len(sys.argv) > 1 else "target/release/qgail"
PASSES = int(sys.argv[2]) if len(sys.argv) > 2 else 3
ROUNDS = int(sys.argv[3]) if len(sys.argv) > 3 else 30
SIZES = [tuple(int(v) for v in s.split(",")) for s in sys.argv[4:]] or [
    (4, 3, 4096), (6, 2, 4096), (8, 2, 4096), (8, 10, 1024), (12, 2, 1024)]
TARGET = 1.8


def measure(n, layers, batch):
    out = subprocess.run(
        [QGAIL, "bench", "circuit", "--qubits", str(n), "--layers", str(layers),
         "--batch", str(batch), "--scaling", "--reps", str(ROUNDS), "--json"],
        check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


runs = {size: [] for size in SIZES}
for p in range(PASSES):
    for size in SIZES:
        runs[size].append(measure(*size))
    print(f"pass {p + 1} of {PASSES} done", file=sys.stderr, flush=True)

heads = " | ".join(f"pass {p + 1}" for p in range(PASSES))
print(f"| qubits, L, batch | {heads} | median | ceiling | of the ceiling |")
print("|---|" + "---|" * (PASSES + 3))
for size, rs in runs.items():
    ratios = [r["ratio_to_mean_core"] for r in rs]
    cells = " | ".join(f"{r['ratio_to_mean_core']:.2f} ({r['ceiling']:.2f})" for r in rs)
    print(f"| {', '.join(map(str, size))} | {cells} | {statistics.median(ratios):.2f} "
          f"| {statistics.median(r['ceiling'] for r in rs):.2f} "
          f"| {statistics.median(r['of_ceiling'] for r in rs):.2f} |")
CORES = 1.9
every = [all(runs[s][p]["ratio_to_mean_core"] >= TARGET for s in SIZES) for p in range(PASSES)]
full = [all(runs[s][p]["ceiling"] >= CORES for s in SIZES) for p in range(PASSES)]
print(f"\npasses in which every size reached {TARGET}: {sum(every)} of {PASSES}")
print(f"passes with every ceiling at least {CORES} (two full cores): {sum(full)}; "
      f"every size reached {TARGET} in {sum(e and f for e, f in zip(every, full))} of them")
