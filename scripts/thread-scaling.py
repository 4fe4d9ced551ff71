#!/usr/bin/env python3
"""Thread scaling of the circuit kernels (issue 18): forward + VJP samples/s with 1 and with
2 rayon threads, interleaved pairs, medians and their ratio, for the sizes of the issue's table.

    python3 scripts/thread-scaling.py [path/to/qgail] [pairs] [max_steal]

Columns:
- "pair ratio": the median over pairs of (2-thread rate / 1-thread rate). Each pair runs the two
  thread counts back to back, so a change in the machine's speed between pairs (other tenants
  of the host) cancels in the median of the pair ratios.
- "busy cores": the 2-thread run's CPU seconds per wall second (2 = no thread ever waits or is
  descheduled).
- "CPU efficiency": samples per CPU-second at 2 threads over the same at 1 thread: the parallel
  overhead of the kernel itself (1.00 = none), insensitive to time the threads did not run.
- "steal": the share of both CPUs' time that the hypervisor gave to other guests during the
  2-thread run (the `steal` column of /proc/stat; always 0 on bare metal). A thread that is not
  scheduled cannot be made faster by the kernel, so the last column repeats the pair ratio over
  the pairs whose two runs both saw less than `max_steal` (default 0.03) steal.

Run it on an otherwise idle machine: a second busy process takes one of the two cores and the
ratio measures the load, not the kernels.
"""
import json
import statistics
import subprocess
import sys

QGAIL = sys.argv[1] if len(sys.argv) > 1 else "target/release/qgail"
PAIRS = int(sys.argv[2]) if len(sys.argv) > 2 else 5
MAX_STEAL = float(sys.argv[3]) if len(sys.argv) > 3 else 0.03
SIZES = [(4, 3, 4096), (6, 2, 4096), (8, 2, 4096), (8, 10, 1024), (12, 2, 1024)]


def cpu_times():
    """The aggregate `cpu` line of /proc/stat (jiffies), or None off Linux."""
    try:
        with open("/proc/stat") as f:
            return [int(v) for v in f.readline().split()[1:]]
    except OSError:
        return None


def steal_share(a, b):
    if a is None or b is None:
        return 0.0
    d = [y - x for x, y in zip(a, b)]
    total = sum(d[:8])
    return d[7] / total if total > 0 and len(d) > 7 else 0.0


def rate(n, layers, batch, threads):
    before = cpu_times()
    out = subprocess.run(
        [QGAIL, "bench", "circuit", "--qubits", str(n), "--layers", str(layers),
         "--batch", str(batch), "--threads", str(threads), "--reps", "10", "--json"],
        check=True, capture_output=True, text=True).stdout
    after = cpu_times()
    d = json.loads(out.strip().splitlines()[-1])
    return (d["forward_vjp_samples_per_s"], d["forward_vjp_samples_per_cpu_s"],
            steal_share(before, after))


def med(xs):
    return f"{statistics.median(xs):.2f}" if xs else "–"


print("| qubits, L, batch | 1 thread | 2 threads | pair ratio | busy cores | CPU efficiency "
      f"| steal (2 threads) | pair ratio, steal < {MAX_STEAL:.0%} (pairs) |")
print("|---|---|---|---|---|---|---|---|")
for n, layers, batch in SIZES:
    rows = []
    for _ in range(PAIRS):
        w1, c1, s1 = rate(n, layers, batch, 1)
        w2, c2, s2 = rate(n, layers, batch, 2)
        rows.append((w1, w2, w2 / w1, w2 / c2, c2 / c1, s2, max(s1, s2)))
    calm = [r[2] for r in rows if r[6] < MAX_STEAL]
    print(f"| {n}, {layers}, {batch} | {statistics.median(r[0] for r in rows):,.0f} "
          f"| {statistics.median(r[1] for r in rows):,.0f} | {med([r[2] for r in rows])} "
          f"| {med([r[3] for r in rows])} | {med([r[4] for r in rows])} "
          f"| {statistics.median(r[5] for r in rows):.1%} | {med(calm)} ({len(calm)}) |",
          flush=True)
