#!/usr/bin/env python3
"""Thread scaling of the circuit kernels (issue 18): forward + VJP samples/s with 1 and with
2 rayon threads, for the sizes of the issue's table (or the `N,L,BATCH` triples given).

    python3 scripts/thread-scaling.py [path/to/qgail] [rounds] [max_steal] [N,L,BATCH ...]

The two vCPUs of a virtual machine need not be equally fast (on the development machine their
single-thread rates have differed by up to 1.5x within minutes), so one round runs one thread
pinned to each CPU in turn and then two threads, back to back, and the 2-thread rate is
compared with the mean of the two single-core rates: a kernel that scales perfectly gives 2.00
however unequal the cores are, while a ratio to one unpinned single-thread run is 1 + (slower
core / faster core) at best when that run lands on the faster core.

Columns (medians over rounds):
- "ratio to the mean core": 2-thread rate / mean of the two pinned 1-thread rates.
- "ratio to the faster core": 2-thread rate / the faster pinned 1-thread rate (the stricter
  reading, bounded by 1 + slower/faster).
- "busy cores": the 2-thread run's CPU seconds per wall second (2 = no thread ever waits or is
  descheduled).
- "CPU efficiency": samples per CPU-second at 2 threads over the mean of the same at 1 thread:
  the parallel overhead of the kernel itself (1.00 = none), insensitive to time the threads did
  not run.
- "two processes": two independent 1-thread runs at the same time, one pinned to each CPU,
  their summed rate over the mean of the pinned 1-thread rates: what the two cores give when
  nothing is shared in software (no rayon, no common memory), the ceiling for the 2-thread
  ratio on this machine. Two vCPUs that share a physical core's execution units or a power
  budget give less than 2.00 here, however the kernel is written.
- "of the ceiling": the 2-thread rate over that summed rate (1.00: the kernel loses nothing to
  threading beyond what the hardware takes).
- "steal": the share of both CPUs' time that the hypervisor gave to other guests during the
  2-thread run (the `steal` column of /proc/stat; always 0 on bare metal). A thread that is not
  scheduled cannot be made faster by the kernel, so the last column repeats the first ratio over
  the rounds whose three runs all saw less than `max_steal` (default 0.03) steal.

Run it on an otherwise idle machine: a second busy process takes one of the two cores and the
ratio measures the load, not the kernels.
"""
import json
import os
import statistics
import subprocess
import sys

QGAIL = sys.argv[1] if len(sys.argv) > 1 else "target/release/qgail"
PAIRS = int(sys.argv[2]) if len(sys.argv) > 2 else 5
MAX_STEAL = float(sys.argv[3]) if len(sys.argv) > 3 else 0.03
SIZES = [tuple(int(v) for v in s.split(",")) for s in sys.argv[4:]] or [(4, 3, 4096), (6, 2, 4096), (8, 2, 4096), (8, 10, 1024), (12, 2, 1024)]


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


def pin(cpu):
    """A `preexec_fn` that keeps the child on one CPU (None: no pinning, or not on Linux)."""
    if cpu is None or not hasattr(os, "sched_setaffinity"):
        return None
    return lambda: os.sched_setaffinity(0, {cpu})


def rate(n, layers, batch, threads, cpu=None):
    before = cpu_times()
    out = subprocess.run(
        [QGAIL, "bench", "circuit", "--qubits", str(n), "--layers", str(layers),
         "--batch", str(batch), "--threads", str(threads), "--reps", "10", "--json"],
        check=True, capture_output=True, text=True, preexec_fn=pin(cpu)).stdout
    after = cpu_times()
    d = json.loads(out.strip().splitlines()[-1])
    return (d["forward_vjp_samples_per_s"], d["forward_vjp_samples_per_cpu_s"],
            steal_share(before, after))


def rate_pair(n, layers, batch):
    """Two 1-thread runs started together, pinned to the two CPUs: their summed rate."""
    args = [QGAIL, "bench", "circuit", "--qubits", str(n), "--layers", str(layers),
            "--batch", str(batch), "--threads", "1", "--reps", "10", "--json"]
    cpus = CPUS if len(CPUS) == 2 else [None, None]
    ps = [subprocess.Popen(args, stdout=subprocess.PIPE, text=True, preexec_fn=pin(c))
          for c in cpus]
    total = 0.0
    for p in ps:
        out, _ = p.communicate()
        if p.returncode != 0:
            raise SystemExit(f"bench failed: {out}")
        total += json.loads(out.strip().splitlines()[-1])["forward_vjp_samples_per_s"]
    return total


def med(xs):
    return f"{statistics.median(xs):.2f}" if xs else "–"


CPUS = sorted(os.sched_getaffinity(0))[:2] if hasattr(os, "sched_getaffinity") else []
print("| qubits, L, batch | 1 thread, CPU a | 1 thread, CPU b | 2 threads | ratio to the mean core "
      "| ratio to the faster core | busy cores | CPU efficiency | two processes | of the ceiling "
      f"| steal (2 threads) | ratio to the mean core, steal < {MAX_STEAL:.0%} (rounds) |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
for n, layers, batch in SIZES:
    rows = []
    for _ in range(PAIRS):
        # One round: one thread on each CPU in turn, then two threads, back to back.
        a = rate(n, layers, batch, 1, CPUS[0] if len(CPUS) == 2 else None)
        b = rate(n, layers, batch, 1, CPUS[1] if len(CPUS) == 2 else None)
        w2, c2, s2 = rate(n, layers, batch, 2)
        pair = rate_pair(n, layers, batch)
        mean1 = (a[0] + b[0]) / 2
        rows.append((a[0], b[0], w2, w2 / mean1, w2 / max(a[0], b[0]), w2 / c2,
                     c2 / ((a[1] + b[1]) / 2), s2, max(a[2], b[2], s2), pair / mean1, w2 / pair))
    calm = [r[3] for r in rows if r[8] < MAX_STEAL]
    col = lambda i: [r[i] for r in rows]
    print(f"| {n}, {layers}, {batch} | {statistics.median(col(0)):,.0f} "
          f"| {statistics.median(col(1)):,.0f} | {statistics.median(col(2)):,.0f} "
          f"| {med(col(3))} | {med(col(4))} | {med(col(5))} | {med(col(6))} "
          f"| {med(col(9))} | {med(col(10))} | {statistics.median(col(7)):.1%} | {med(calm)} ({len(calm)}) |", flush=True)
