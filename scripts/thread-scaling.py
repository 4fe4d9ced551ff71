#!/usr/bin/env python3
"""Thread scaling of the circuit kernels (issue 18): forward + VJP samples/s with 1 and with
2 rayon threads, interleaved pairs, medians and their ratio, for the sizes of the issue's table.

    python3 scripts/thread-scaling.py [path/to/qgail] [pairs]

"Busy cores" is the 2-thread run's CPU seconds per wall second (2 = no thread ever waits).
Each pair runs the two thread counts back to back, so a change in the machine's speed between
pairs (other tenants of the host) cancels in the median of the pair ratios. Run it on an
otherwise idle machine: a second busy process takes one of the two cores and the
ratio measures the load, not the kernels.
"""
import json
import statistics
import subprocess
import sys

QGAIL = sys.argv[1] if len(sys.argv) > 1 else "target/release/qgail"
PAIRS = int(sys.argv[2]) if len(sys.argv) > 2 else 5
SIZES = [(4, 3, 4096), (6, 2, 4096), (8, 2, 4096), (8, 10, 1024), (12, 2, 1024)]


def rate(n, layers, batch, threads):
    out = subprocess.run(
        [QGAIL, "bench", "circuit", "--qubits", str(n), "--layers", str(layers),
         "--batch", str(batch), "--threads", str(threads), "--reps", "10", "--json"],
        check=True, capture_output=True, text=True).stdout
    d = json.loads(out.strip().splitlines()[-1])
    return d["forward_vjp_samples_per_s"], d["forward_vjp_samples_per_cpu_s"]


print("| qubits, L, batch | 1 thread | 2 threads | ratio of medians | median of pair ratios "
      "| busy cores at 2 threads |")
print("|---|---|---|---|---|---|")
for n, layers, batch in SIZES:
    one, two, busy = [], [], []
    for _ in range(PAIRS):
        one.append(rate(n, layers, batch, 1)[0])
        w, c = rate(n, layers, batch, 2)
        two.append(w)
        busy.append(w / c)
    m1, m2 = statistics.median(one), statistics.median(two)
    pair = statistics.median(b / a for a, b in zip(one, two))
    print(f"| {n}, {layers}, {batch} | {m1:,.0f} | {m2:,.0f} | {m2 / m1:.2f} | {pair:.2f} "
          f"| {statistics.median(busy):.2f} |", flush=True)
