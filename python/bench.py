#!/usr/bin/env python3
"""Speed of the Python package against its baselines, measured in one session, interleaved.

1. ``Circuit.vjp`` (forward + adjoint VJP) on the CartPole policy circuit (4 qubits,
   3 variational layers, CZ ring, observable Z0 Z1 Z2 Z3) at batch 4096, against
   ``qgail bench circuit --json`` on the same circuit (its ``forward_vjp_samples_per_s``).
   Target: Python ≥ 90 % of the binary.
2. Gymnasium's own ``CartPole-v1`` (``gymnasium.make``, its default wrappers) against
   ``qgail/CartPole-v1`` (``gymnasium.make`` after ``qgail.gym.register()``): steps/s of
   one environment, random actions drawn beforehand, reset when an episode ends (the
   workload of ``scripts/bench_gymnasium.py``, imported from there). Target ≥ 20×.
3. ``gymnasium.make_vec("CartPole-v1", N, vectorization_mode="sync")`` (SyncVectorEnv)
   against ``gymnasium.make_vec("qgail/CartPole-v1", N)`` (one native call per step), N = 16
   copies, steps/s over all copies. Target ≥ 20×.
4. A training step on the circuit of item 1 (``expval`` then ``vjp`` on the same values), with
   and without ``keep=True`` (the forward pass kept for the VJP): samples/s of each.

Every figure is the median of ``--rounds`` measurements; the rounds alternate baseline and
qgail so that load on a shared machine hits both alike. Use the release build
(``pip install ./python``) and the release binary (``cargo build --release``)::

    python python/bench.py --qgail-bin target/release/qgail [--threads 2] [--json] [--circuit-only]
    python python/bench.py --keep-sweep [--threads 1] [--rounds 7]
"""

import argparse
import importlib.util
import glob
import json
import os
import statistics
import subprocess
import sys
import time

# Import the installed package, not the source folder beside this script, unless that
# folder is what is installed (`maturin develop` puts the compiled extension there).
_here = os.path.dirname(os.path.abspath(__file__))
if not glob.glob(os.path.join(_here, "qgail", "_native*")):
    sys.path = [p for p in sys.path if os.path.abspath(p or ".") != _here]

import numpy as np

import qgail
import qgail.gym


def _rate(work, batch, reps):
    """Samples/s of ``work()`` on `batch` samples: one warm-up call, then the median over
    `reps` timed runs of ≥ 50 ms each."""
    work()
    rates = []
    for _ in range(reps):
        t0, done = time.perf_counter(), 0
        while done == 0 or time.perf_counter() - t0 < 0.05:
            work()
            done += batch
        rates.append(done / (time.perf_counter() - t0))
    return statistics.median(rates)


def _workload(batch, qubits=4, layers=3):
    """The circuit of `qgail bench circuit` (its `peer_circuit`: one observable, Z on every
    qubit), its parameters, inputs and a cotangent of ones."""
    obs = " ".join(f"Z{q}" for q in range(qubits))
    c = qgail.Circuit({"qubits": qubits, "layers": layers, "observables": [obs]})
    x = np.random.default_rng(1).standard_normal((batch, qubits))
    return c, c.params, x, np.ones((batch, 1))


def circuit_python(batch, reps):
    """Forward+VJP samples/s of Circuit.vjp."""
    c, p, x, cot = _workload(batch)
    return _rate(lambda: c.vjp(p, x, cot), batch, reps)


def step_python(batch, reps, keep, qubits=4, layers=3):
    """Samples/s of a training step, ``expval`` then ``vjp`` on the same values, with the
    forward pass kept for the VJP or not."""
    c, p, x, cot = _workload(batch, qubits, layers)

    def step():
        c.expval(p, x, keep=keep)
        c.vjp(p, x, cot)

    return _rate(step, batch, reps)


# (qubits, layers, batch) of `--keep-sweep`.
KEEP_SWEEP = [(2, 3, 1024), (4, 3, 64), (4, 3, 256), (4, 3, 1024), (4, 3, 4096), (4, 8, 1024),
              (6, 3, 1024), (6, 3, 4096), (8, 3, 1024), (8, 10, 256)]


def keep_sweep(rounds):
    """Item 4 over circuit sizes: kept over recomputed, medians of interleaved rounds."""
    print(f"expval + vjp, kept over recomputed, medians of {rounds} interleaved rounds")
    for n, layers, batch in KEEP_SWEEP:
        r = {True: [], False: []}
        for i in range(rounds):
            for keep in ((True, False) if i % 2 else (False, True)):
                r[keep].append(step_python(batch, 3, keep, n, layers))
        ratio = statistics.median(r[True]) / statistics.median(r[False])
        print(f"  {n} qubits, L = {layers}, batch {batch:>5}: {ratio:.2f}")


def circuit_binary(binary, batch, reps, threads):
    cmd = [binary, "bench", "circuit", "--qubits", "4", "--layers", "3",
           "--batch", str(batch), "--reps", str(reps), "--json"]
    if threads:
        cmd += ["--threads", str(threads)]
    out = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
    return out["forward_vjp_samples_per_s"]


def gymnasium_workload():
    """The environment workload of scripts/bench_gymnasium.py (the Gymnasium side of
    `qgail bench env`): `bench_single` and `bench_vec`, reused as they are."""
    path = os.path.join(os.path.dirname(_here), "scripts", "bench_gymnasium.py")
    spec = importlib.util.spec_from_file_location("bench_gymnasium", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.bench_single, module.bench_vec


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--qgail-bin", default="target/release/qgail")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--batch", type=int, default=4096)
    p.add_argument("--threads", type=int, default=0, help="rayon threads (0: all cores)")
    p.add_argument("--gym-steps", type=int, default=20_000, help="Gymnasium's steps per measurement")
    p.add_argument("--qgail-steps", type=int, default=200_000, help="qgail's steps per measurement")
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--json", action="store_true")
    p.add_argument("--circuit-only", action="store_true",
                   help="only the circuit: items 1 and 4, without Gymnasium")
    p.add_argument("--keep-sweep", action="store_true",
                   help="only item 4, over circuit sizes from 2 to 8 qubits")
    args = p.parse_args()
    if args.threads:
        # The extension's rayon pool reads this when it first starts.
        os.environ["RAYON_NUM_THREADS"] = str(args.threads)
    if args.keep_sweep:
        keep_sweep(args.rounds)
        return
    qgail.gym.register()
    single, vector = gymnasium_workload()

    r = {k: [] for k in ("vjp_python", "vjp_binary", "step_plain", "step_kept", "gym_single",
                         "qgail_single", "gym_sync", "qgail_vec")}
    for _ in range(args.rounds):
        r["vjp_binary"].append(circuit_binary(args.qgail_bin, args.batch, 5, args.threads))
        r["vjp_python"].append(circuit_python(args.batch, 5))
        r["step_plain"].append(step_python(args.batch, 5, False))
        r["step_kept"].append(step_python(args.batch, 5, True))
        if args.circuit_only:
            continue
        r["gym_single"].append(single("CartPole-v1", args.gym_steps, 0))
        r["qgail_single"].append(single("qgail/CartPole-v1", args.qgail_steps, 0))
        r["gym_sync"].append(vector("CartPole-v1", args.gym_steps, args.num_envs, "sync", 0))
        # No mode: Gymnasium takes the registered vector entry point, qgail.gym.VecEnv.
        r["qgail_vec"].append(vector("qgail/CartPole-v1", args.qgail_steps, args.num_envs, None, 0))
    med = {k: statistics.median(v) for k, v in r.items() if v}
    ratios = {"vjp_python_over_binary": med["vjp_python"] / med["vjp_binary"],
              "step_kept_over_plain": med["step_kept"] / med["step_plain"]}
    if not args.circuit_only:
        ratios["single_qgail_over_gymnasium"] = med["qgail_single"] / med["gym_single"]
        ratios["vec_qgail_over_sync_vector_env"] = med["qgail_vec"] / med["gym_sync"]
    if args.json:
        print(json.dumps({"medians": med, "ratios": ratios, "rounds": r,
                          "batch": args.batch, "num_envs": args.num_envs,
                          "threads": args.threads or os.cpu_count()}))
        return
    print(f"medians of {args.rounds} interleaved rounds (rayon threads: {args.threads or 'all'})")
    print(f"Circuit.vjp, batch {args.batch}:  python {med['vjp_python']:>12.0f} samples/s   "
          f"qgail bench circuit {med['vjp_binary']:>12.0f}   ratio {ratios['vjp_python_over_binary']:.2f} (target ≥ 0.90)")
    print(f"expval + vjp, batch {args.batch}: kept {med['step_kept']:>12.0f} samples/s   "
          f"recomputed {med['step_plain']:>12.0f}   ratio {ratios['step_kept_over_plain']:.2f}")
    if args.circuit_only:
        return
    print(f"CartPole single env:  qgail {med['qgail_single']:>12.0f} steps/s   "
          f"Gymnasium {med['gym_single']:>10.0f}   ratio {ratios['single_qgail_over_gymnasium']:.1f}× (target ≥ 20×)")
    print(f"CartPole {args.num_envs} copies:    qgail {med['qgail_vec']:>12.0f} steps/s   "
          f"SyncVectorEnv {med['gym_sync']:>6.0f}   ratio {ratios['vec_qgail_over_sync_vector_env']:.1f}× (target ≥ 20×)")


if __name__ == "__main__":
    main()
