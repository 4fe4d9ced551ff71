"""qgail.qubit against PennyLane's default.qubit and lightning.qubit on a broadcast QNode:
a data re-uploading ansatz (an RY/RZ encoding, then RX, RY, RZ on every qubit and a CZ
ring, L times), ``expval(Z0 Z1 … Zn-1)`` over a batch of inputs broadcast as one
parameter axis; value and the gradient of the batch's sum with respect to the weights
(``diff_method="adjoint"``; default.qubit with ``"backprop"``, its fastest here, and with
``--slow`` also its adjoint, which splits a broadcast tape into one tape per row: minutes).
Medians of interleaved repeats, in one process:

    python python/bench_pennylane.py [--qubits 4 8] [--layers 3] [--batch 1024] [--repeats 3]
        [--floor] [--no-lightning]

``--floor`` adds the floor of every device on this QNode: qgail.qubit with its ``execute`` and
``compute_vjp`` answering with the results of one real call, so that only PennyLane's own work
remains (building the tape from the QNode, its transforms, the autograd interface). No device
can be faster than it, so default.qubit's time over it is the largest ratio any device can show.
"""

import argparse
import statistics
import time

import numpy as np
import pennylane as qml
from pennylane import numpy as pnp


def make(device, n, layers, diff):
    @qml.qnode(qml.device(device, wires=n), diff_method=diff)
    def f(w, x):
        for layer in range(layers):
            for q in range(n):
                qml.RY(x[:, q], wires=q)
                qml.RZ(x[:, q], wires=q)
            for q in range(n):
                qml.RX(w[layer, q, 0], wires=q)
                qml.RY(w[layer, q, 1], wires=q)
                qml.RZ(w[layer, q, 2], wires=q)
            for q in range(n):
                qml.CZ(wires=[q, (q + 1) % n])
        return qml.expval(qml.prod(*[qml.PauliZ(q) for q in range(n)]))
    return f


class NoWork:
    """While active, qgail.qubit's `execute` and `compute_vjp` return what their first call
    returned, doing no work (the benchmark calls them with the same tapes every time)."""

    def __init__(self):
        from qgail.pennylane import QgailQubit
        self.cls, self.saved = QgailQubit, {}
        self.real = (QgailQubit.execute, QgailQubit.compute_vjp)

    def __enter__(self):
        real_ex, real_vjp = self.real
        saved = self.saved

        def execute(dev, circuits, execution_config=None):
            if "e" not in saved:
                saved["e"] = real_ex(dev, circuits, execution_config)
            return saved["e"]

        def compute_vjp(dev, circuits, cotangents, execution_config=None):
            if "v" not in saved:
                saved["v"] = real_vjp(dev, circuits, cotangents, execution_config)
            return saved["v"]

        self.cls.execute, self.cls.compute_vjp = execute, compute_vjp
        return self

    def __exit__(self, *exc):
        self.cls.execute, self.cls.compute_vjp = self.real


def time_one(f, w, x):
    t0 = time.perf_counter()
    g = qml.grad(lambda w: pnp.sum(f(w, x)))(w)
    return time.perf_counter() - t0, g


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--qubits", type=int, nargs="+", default=[4, 8])
    p.add_argument("--layers", type=int, default=3)
    p.add_argument("--batch", type=int, default=1024)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--slow", action="store_true", help="also default.qubit's adjoint")
    p.add_argument("--no-lightning", action="store_true",
                   help="leave out lightning.qubit (the slowest: about 20 s a call here)")
    p.add_argument("--floor", action="store_true",
                   help="also the floor: qgail.qubit doing no work (PennyLane's own time)")
    a = p.parse_args()
    for n in a.qubits:
        rng = np.random.default_rng(0)
        w = pnp.array(rng.uniform(0, 2 * np.pi, (a.layers, n, 3)), requires_grad=True)
        x = pnp.array(rng.normal(size=(a.batch, n)), requires_grad=False)
        runs = {"qgail.qubit adjoint": make("qgail.qubit", n, a.layers, "adjoint"),
                "default.qubit backprop": make("default.qubit", n, a.layers, "backprop"),
                "lightning.qubit adjoint": make("lightning.qubit", n, a.layers, "adjoint")}
        if a.no_lightning:
            del runs["lightning.qubit adjoint"]
        if a.slow:
            runs["default.qubit adjoint"] = make("default.qubit", n, a.layers, "adjoint")
        if a.floor:
            runs["floor (no device work)"] = make("qgail.qubit", n, a.layers, "adjoint")
        times = {k: [] for k in runs}
        grads = {}
        no_work = NoWork()
        if a.floor:  # its one real call, outside the timings
            with no_work:
                time_one(runs["floor (no device work)"], w, x)
        for _ in range(a.repeats):
            for k, f in runs.items():
                if k.startswith("floor"):
                    with no_work:
                        t, grads[k] = time_one(f, w, x)
                else:
                    t, grads[k] = time_one(f, w, x)
                times[k].append(t)
        base = statistics.median(times["qgail.qubit adjoint"])
        print(f"{n} qubits, L = {a.layers}, batch {a.batch}: value + gradient, median of "
              f"{a.repeats}")
        for k in runs:
            m = statistics.median(times[k])
            err = float(np.max(np.abs(grads[k] - grads["qgail.qubit adjoint"])))
            print(f"  {k:<24} {m:9.3f} s   {m / base:8.1f}x qgail.qubit's time   "
                  f"max |grad diff| {err:.1e}")
        if a.floor:
            floor = statistics.median(times["floor (no device work)"])
            dq = statistics.median(times["default.qubit backprop"])
            print(f"  the largest ratio any device can show over default.qubit here: "
                  f"{dq / floor:.1f}x (qgail.qubit: {dq / base:.1f}x)")


if __name__ == "__main__":
    main()
