#!/usr/bin/env python3
"""Reference ρ(T) of the sensor models from QuTiP's `mesolve`, for the Rust cross-check
`crates/qgail-core/tests/sensor_qutip.rs`.

Independent of the Rust code: the Hamiltonian (eq 35, with one σz⊗σz coupling per neighbour
pair for n = 2) and the jumps (eq 34: rate η/2 on σn, n = (sin ϑ, 0, cos ϑ), ϑ = π/4, η = 0.1;
eq 37: rate γ+ = 0.1 on σ+ = |0⟩⟨1|) are written out here from the paper, qubit 0 leftmost in
the Kronecker product, and integrated step by step with piecewise-constant controls
`μ_kj = 0.8 sin(0.37 (k p + j)) − 0.3` (p controls per step), T = 5, Δt = 0.1, from |+⟩^⊗n.

Run once in a throwaway virtual environment:

    python3 -m venv /tmp/qutipvenv && /tmp/qutipvenv/bin/pip install qutip numpy
    /tmp/qutipvenv/bin/python scripts/qutip_sensor_reference.py \
        > crates/qgail-core/tests/data/qutip_sensor_reference.json
"""

import json
import sys

import numpy as np
import qutip

T, DT, OMEGA0 = 5.0, 0.1, 1.0
ETA, GAMMA_PLUS = 0.1, 0.1
THETA = np.pi / 4
ATOL, RTOL = 1e-12, 1e-10

I2 = np.eye(2, dtype=complex)
SX = np.array([[0, 1], [1, 0]], dtype=complex)
SY = np.array([[0, -1j], [1j, 0]], dtype=complex)
SZ = np.array([[1, 0], [0, -1]], dtype=complex)
SPLUS = np.array([[0, 1], [0, 0]], dtype=complex)  # (σ1 + iσ2)/2


def on(op, i, n):
    """`op` on qubit i of n (qubit 0 leftmost)."""
    out = np.array([[1.0 + 0j]])
    for q in range(n):
        out = np.kron(out, op if q == i else I2)
    return out


def case(noise, n):
    fields = [SX, SY, SZ] if noise == "dephasing" else [SX, SY]
    controls_h = [on(s, q, n) for q in range(n) for s in fields]
    controls_h += [on(SZ, q, n) @ on(SZ, q + 1, n) for q in range(n - 1)]
    p = len(controls_h)
    steps = int(round(T / DT))
    mu = [[0.8 * np.sin(0.37 * (k * p + j)) - 0.3 for j in range(p)] for k in range(steps)]
    h0 = sum(on(SZ, q, n) for q in range(n)) * (OMEGA0 / 2)
    if noise == "dephasing":
        sn = np.sin(THETA) * SX + np.cos(THETA) * SZ
        jumps = [np.sqrt(ETA / 2) * on(sn, q, n) for q in range(n)]
    else:
        jumps = [np.sqrt(GAMMA_PLUS) * on(SPLUS, q, n) for q in range(n)]
    dims = [[2] * n, [2] * n]
    plus = np.array([1, 1], dtype=complex) / np.sqrt(2)
    psi = np.array([1.0 + 0j])
    for _ in range(n):
        psi = np.kron(psi, plus)
    rho = qutip.Qobj(np.outer(psi, psi.conj()), dims=dims)
    c_ops = [qutip.Qobj(j, dims=dims) for j in jumps]
    opts = {"atol": ATOL, "rtol": RTOL, "nsteps": 100000, "method": "adams"}
    for k in range(steps):
        h = h0 + sum(u * hj for u, hj in zip(mu[k], controls_h))
        res = qutip.mesolve(qutip.Qobj(h, dims=dims), rho, [0.0, DT], c_ops=c_ops, options=opts)
        rho = res.states[-1]
    m = rho.full()
    return {
        "noise": noise,
        "qubits": n,
        "controls": mu,
        "rho_re": m.real.tolist(),
        "rho_im": m.imag.tolist(),
    }


def main():
    cases = [case(noise, n) for n in (1, 2) for noise in ("dephasing", "emission")]
    out = {
        "about": "rho(T) from qutip.mesolve, scripts/qutip_sensor_reference.py",
        "qutip": qutip.__version__,
        "time": T,
        "dt": DT,
        "atol": ATOL,
        "rtol": RTOL,
        "cases": cases,
    }
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
