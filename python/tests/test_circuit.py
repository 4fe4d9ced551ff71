"""qgail.Circuit against PennyLane's default.qubit (an independent simulator with
autograd): values, adjoint and parameter-shift gradients (parameters and inputs) on
random gate-list circuits that use every gate kind and every angle form, and the
exported OpenQASM against the circuit's own values."""

import json
import re
from pathlib import Path

import numpy as np
import pennylane as qml
import pytest
from pennylane import numpy as pnp

import qgail

ROOT = Path(__file__).resolve().parents[2]
TOL = 1e-10
ONE_QUBIT = ["rx", "ry", "rz", "h", "x"]
TWO_QUBIT = ["cz", "cnot", "rzz"]
ROTATIONS = {"rx", "ry", "rz", "rzz"}
N_PARAMS, N_INPUTS = 4, 3


def random_angle(rng, gate):
    mode = ["angle", "param", "input-fixed", "input-param"][rng.integers(4)]
    if mode == "angle":
        gate["angle"] = float(rng.normal())
    elif mode == "param":
        gate["param"] = int(rng.integers(N_PARAMS))
    else:
        gate["input"] = int(rng.integers(N_INPUTS))
        if mode == "input-fixed":
            gate["scale"] = float(rng.normal())
        else:
            gate["param"] = int(rng.integers(N_PARAMS))


def random_observable(rng, n):
    """(text, [(coefficient, [(pauli, qubit)])]) with 1-2 terms, sometimes the identity."""
    terms = []
    for _ in range(rng.integers(1, 3)):
        coeff = float(np.round(rng.normal(), 3))
        k = int(rng.integers(0, n + 1))
        qubits = sorted(rng.choice(n, size=k, replace=False).tolist())
        terms.append((coeff, [(str(rng.choice(list("XYZ"))), q) for q in qubits]))
    text = " + ".join(
        f"{c}*" + (" ".join(f"{p}{q}" for p, q in fs) if fs else "I") for c, fs in terms
    )
    return text, terms


def random_spec(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 5))
    kinds = ONE_QUBIT + (TWO_QUBIT if n > 1 else [])
    order = list(rng.permutation(kinds)) + list(rng.choice(kinds, size=int(rng.integers(3, 10))))
    gates = []
    for name in order:
        qubits = rng.choice(n, size=2, replace=False) if name in TWO_QUBIT else [rng.integers(n)]
        g = {"gate": str(name), "qubits": [int(q) for q in qubits]}
        if name in ROTATIONS:
            random_angle(rng, g)
        gates.append(g)
    obs = [random_observable(rng, n) for _ in range(int(rng.integers(1, 4)))]
    spec = {
        "qubits": n,
        "gates": gates,
        "num_params": N_PARAMS,
        "num_inputs": N_INPUTS,
        "observables": [t for t, _ in obs],
        "params": rng.normal(size=N_PARAMS).tolist(),
    }
    inputs = rng.normal(size=(3, N_INPUTS))
    return spec, [terms for _, terms in obs], inputs, rng


PAULI = {"X": qml.PauliX, "Y": qml.PauliY, "Z": qml.PauliZ}


def pl_observable(terms):
    total = None
    for coeff, factors in terms:
        op = qml.Identity(0) if not factors else PAULI[factors[0][0]](factors[0][1])
        for p, q in factors[1:]:
            op = op @ PAULI[p](q)
        total = coeff * op if total is None else total + coeff * op
    return total


def pl_angle(g, p, x):
    if "angle" in g:
        return g["angle"]
    if "input" in g:
        scale = p[g["param"]] if "param" in g else g.get("scale", 1.0)
        return scale * x[g["input"]]
    return p[g["param"]]


def pl_function(spec, obs_terms, k):
    """Observable k's expectation as a function of z = (params, inputs), on PennyLane."""
    n = spec["qubits"]
    dev = qml.device("default.qubit", wires=n)
    op = pl_observable(obs_terms[k])

    @qml.qnode(dev, interface="autograd", diff_method="backprop")
    def circuit(z):
        p, x = z[:N_PARAMS], z[N_PARAMS:]
        for g in spec["gates"]:
            q = g["qubits"]
            name = g["gate"]
            if name in ("rx", "ry", "rz"):
                {"rx": qml.RX, "ry": qml.RY, "rz": qml.RZ}[name](pl_angle(g, p, x), wires=q[0])
            elif name == "rzz":
                qml.IsingZZ(pl_angle(g, p, x), wires=q)
            elif name == "h":
                qml.Hadamard(wires=q[0])
            elif name == "x":
                qml.PauliX(wires=q[0])
            elif name == "cz":
                qml.CZ(wires=q)
            else:
                qml.CNOT(wires=q)
        return qml.expval(op)

    return circuit


def pl_reference(spec, obs_terms, inputs):
    """Values [B, K] and Jacobians [B, K, P], [B, K, I] by PennyLane autograd."""
    fs = [pl_function(spec, obs_terms, k) for k in range(len(obs_terms))]
    h, jp, jx = [], [], []
    for row in inputs:
        z = pnp.array(np.concatenate([spec["params"], row]), requires_grad=True)
        h.append([float(f(z)) for f in fs])
        grads = np.array([qml.grad(f)(z) for f in fs])
        jp.append(grads[:, :N_PARAMS])
        jx.append(grads[:, N_PARAMS:])
    return np.array(h), np.array(jp), np.array(jx)


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("method", ["adjoint", "param-shift"])
def test_values_and_gradients_match_pennylane(seed, method):
    spec, obs_terms, inputs, rng = random_spec(seed)
    c = qgail.Circuit(spec, method=method)
    h_ref, jp_ref, jx_ref = pl_reference(spec, obs_terms, inputs)
    np.testing.assert_allclose(c.expval(None, inputs), h_ref, atol=TOL, rtol=0)
    h, jp, jx = c.jacobian(c.params, inputs)
    np.testing.assert_allclose(h, h_ref, atol=TOL, rtol=0)
    np.testing.assert_allclose(jp, jp_ref, atol=TOL, rtol=0)
    np.testing.assert_allclose(jx, jx_ref, atol=TOL, rtol=0)
    cot = rng.normal(size=h_ref.shape)
    dp, dx = c.vjp(c.params, inputs, cot)
    np.testing.assert_allclose(dp, np.einsum("bk,bkp->p", cot, jp_ref), atol=TOL, rtol=0)
    np.testing.assert_allclose(dx, np.einsum("bk,bki->bi", cot, jx_ref), atol=TOL, rtol=0)


QASM_GATE = re.compile(r"^(\w+)(?:\(([^)]*)\))?\s+(.*);$")


def pl_from_qasm(text, n, obs_texts):
    """A PennyLane circuit from qgail's OpenQASM 2.0 (the qelib1 subset it writes)."""
    lines = [line.strip() for line in text.splitlines()]
    body = [line for line in lines if line and not line.startswith(("//", "OPENQASM", "include", "qreg"))]
    dev = qml.device("default.qubit", wires=n)
    ops = [_obs_from_text(t) for t in obs_texts]

    @qml.qnode(dev)
    def circuit():
        for line in body:
            name, angle, args = QASM_GATE.match(line).groups()
            wires = [int(w) for w in re.findall(r"q\[(\d+)\]", args)]
            gate = {
                "rx": qml.RX, "ry": qml.RY, "rz": qml.RZ, "rzz": qml.IsingZZ,
                "h": qml.Hadamard, "x": qml.PauliX, "cz": qml.CZ, "cx": qml.CNOT,
            }[name]
            if angle is None:
                gate(wires=wires)
            else:
                gate(float(angle), wires=wires)
        return [qml.expval(o) for o in ops]

    return np.array(circuit())


def _obs_from_text(text):
    terms = []
    for term in text.split("+"):
        coeff, _, factors = term.strip().rpartition("*")
        fs = [] if factors.strip() == "I" else [(f[0], int(f[1:])) for f in factors.split()]
        terms.append((float(coeff) if coeff else 1.0, fs))
    return pl_observable(terms)


@pytest.mark.parametrize("seed", range(4))
def test_qasm_of_random_circuits_reproduces_their_values(seed):
    spec, _, inputs, _ = random_spec(100 + seed)
    c = qgail.Circuit(spec)
    for row in inputs:
        text = c.to_qasm(c.params, row)
        got = pl_from_qasm(text, c.num_qubits, c.observables)
        np.testing.assert_allclose(got, c.expval(None, row[None, :])[0], atol=TOL, rtol=0)


def test_cartpole_example_file_and_its_qasm():
    c = qgail.Circuit(ROOT / "examples/circuits/cartpole.toml")
    assert c.num_inputs == 4 and c.inputs.shape[1] == 4
    h = c.expval(c.params, c.inputs)
    for row, want in zip(c.inputs, h):
        got = pl_from_qasm(c.to_qasm(c.params, row), c.num_qubits, c.observables)
        np.testing.assert_allclose(got, want, atol=TOL, rtol=0)
    # The same spec given as a dict builds the same circuit.
    same = qgail.Circuit(json.loads((ROOT / "examples/circuits/sensor_zz.json").read_text()))
    assert same.num_params == qgail.Circuit(ROOT / "examples/circuits/sensor_zz.json").num_params


def test_shots_are_seeded_and_close_to_exact():
    spec, _, inputs, _ = random_spec(3)
    exact = qgail.Circuit(spec).expval(None, inputs)
    a = qgail.Circuit(spec, method="shots:20000:7")
    b = a.with_method("shots:20000:7")
    np.testing.assert_array_equal(a.expval(None, inputs), b.expval(None, inputs))
    assert a.method == "shots:20000:7"
    # 20000 shots: a standard error below 0.01 per unit of coefficient.
    assert np.abs(a.expval(None, inputs) - exact).max() < 0.1
    assert not np.array_equal(a.expval(None, inputs), exact)


def test_large_batch_is_borrowed_and_matches_rows():
    c = qgail.Circuit(ROOT / "examples/circuits/cartpole.toml")
    x = np.random.default_rng(1).normal(size=(1000, 4))
    full = c.expval(None, x)
    np.testing.assert_array_equal(full[17:18], c.expval(None, x[17:18]))
    # Strided and float32 arrays are converted, not rejected.
    x32 = x[::2].astype(np.float32)
    np.testing.assert_array_equal(c.expval(None, x32), c.expval(None, x32.astype(np.float64)))
    np.testing.assert_array_equal(c.expval(None, x[::2]), full[::2])


def test_a_kept_forward_pass_gives_the_same_vjp_bit_for_bit():
    # expval(keep=True) keeps the forward pass for the next vjp on the same values; the
    # result is the recomputed one exactly, and other values are never answered from it.
    c = qgail.Circuit({"qubits": 4, "layers": 3, "observables": ["Z0 Z1", "X2"]})
    rng = np.random.default_rng(3)
    x, y = rng.normal(size=(37, 4)), rng.normal(size=(37, 4))
    cot = rng.normal(size=(37, 2))
    p = c.params
    fresh = c.vjp(p, x, cot)
    np.testing.assert_array_equal(c.expval(p, x, keep=True), c.expval(p, x))
    for got, want in zip(c.vjp(p, x, cot), fresh):
        np.testing.assert_array_equal(got, want)
    # A kept pass on x, then a vjp on y or on other parameters: computed for those values.
    for q, rows in ((p, y), (p + 0.1, x)):
        c.expval(p, x, keep=True)
        want = c.with_method("adjoint").vjp(q, rows, cot)
        for got, w in zip(c.vjp(q, rows, cot), want):
            np.testing.assert_array_equal(got, w)
    # Another gradient method keeps nothing and is unchanged.
    s = c.with_method("param-shift")
    s.expval(p, x, keep=True)
    for got, want in zip(s.vjp(p, x, cot), c.with_method("param-shift").vjp(p, x, cot)):
        np.testing.assert_array_equal(got, want)


def test_errors_are_value_errors_with_the_cli_message(tmp_path):
    with pytest.raises(ValueError, match=r"gates\[0\]: unknown gate `foo`"):
        qgail.Circuit({"qubits": 1, "gates": [{"gate": "foo", "qubits": [0]}], "observables": ["Z0"]})
    bad = tmp_path / "bad.toml"
    bad.write_text('qubits = 25\nlayers = 1\nobservables = ["Z0"]\n')
    with pytest.raises(ValueError, match=r"bad.toml: qubits = 25 is out of range"):
        qgail.Circuit(bad)
    with pytest.raises(ValueError, match="No such file|not found|bad.json"):
        qgail.Circuit(tmp_path / "missing.json")
    with pytest.raises(ValueError, match="unknown gradient method"):
        qgail.Circuit({"qubits": 1, "layers": 1, "observables": ["Z0"]}, method="magic")
    c = qgail.Circuit(ROOT / "examples/circuits/cartpole.toml")
    x = np.zeros((2, 4))
    with pytest.raises(ValueError, match="wrong parameter count"):
        c.expval(np.zeros(3), x)
    with pytest.raises(ValueError, match="expected rows of 4 values"):
        c.expval(None, np.zeros((2, 3)))
    with pytest.raises(ValueError, match="not a finite number"):
        c.expval(None, np.array([[0.0, np.nan, 0.0, 0.0]]))
    with pytest.raises(ValueError, match="cotangent: expected shape"):
        c.vjp(None, x, np.zeros((3, 1)))
    with pytest.raises(ValueError, match="not an array of numbers"):
        c.expval(None, [["a", "b", "c", "d"]])
    with pytest.raises(ValueError, match="input_row"):
        c.to_qasm(None, np.zeros(2))
