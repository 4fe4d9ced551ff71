"""``qml.device("qgail.qubit")`` against PennyLane's ``default.qubit``: values and adjoint
gradients of random circuits over PennyLane's gate set (decomposed into qgail's), Pauli
words, Hamiltonians and variances, parameter broadcasting, and a variational classifier
trained to the same parameters."""

from collections import Counter

import numpy as np
import pytest

qml = pytest.importorskip("pennylane")
from pennylane import numpy as pnp  # noqa: E402

import qgail.pennylane  # noqa: E402,F401  (registers nothing itself: the entry point does)

ONE = ["RX", "RY", "RZ", "PhaseShift", "Rot", "Hadamard", "PauliX", "PauliY", "PauliZ", "S",
       "T", "SX"]
TWO = ["CNOT", "CZ", "CRX", "CRY", "CRZ", "IsingXX", "IsingYY", "IsingZZ", "SWAP"]


def random_ops(rng, n, depth):
    """A random list of (gate name, wires, number of angles)."""
    ops = []
    for _ in range(depth):
        if n > 1 and rng.random() < 0.4:
            name = TWO[rng.integers(len(TWO))]
            wires = [int(w) for w in rng.choice(n, 2, replace=False)]
        else:
            name, wires = ONE[rng.integers(len(ONE))], [int(rng.integers(n))]
        ops.append((name, wires, getattr(qml, name).num_params))
    return ops


def qnode(device, ops, measure, diff_method):
    @qml.qnode(device, diff_method=diff_method)
    def f(params):
        k = 0
        for name, wires, m in ops:
            getattr(qml, name)(*[params[k + j] for j in range(m)], wires=wires)
            k += m
        return measure()
    return f


def measurements(n):
    last = n - 1
    pair = (qml.PauliX(0) @ qml.PauliY(last)) if n > 1 else qml.PauliX(0)
    h = qml.Hamiltonian([0.3, -1.2, 0.5], [qml.PauliZ(0), pair, qml.PauliZ(last)])
    word = (qml.PauliX(last) @ qml.PauliZ(0)) if n > 1 else qml.PauliY(0)
    return lambda: (qml.expval(qml.PauliZ(0)), qml.expval(word), qml.expval(h),
                    qml.var(qml.PauliY(0)), qml.var(h))


@pytest.mark.parametrize("seed", range(8))
def test_random_circuits_match_default_qubit(seed):
    rng = np.random.default_rng(seed)
    n = 1 + seed % 3
    ops = random_ops(rng, n, 12)
    params = pnp.array(rng.uniform(-np.pi, np.pi, sum(m for *_, m in ops)), requires_grad=True)
    measure = measurements(n)
    ours = qnode(qml.device("qgail.qubit", wires=n), ops, measure, "adjoint")
    ref = qnode(qml.device("default.qubit", wires=n), ops, measure, "backprop")
    np.testing.assert_allclose(np.array(ours(params)), np.array(ref(params)), atol=1e-10)
    for k in range(5):
        g = qml.grad(lambda p: ours(p)[k])(params)
        g_ref = qml.grad(lambda p: ref(p)[k])(params)
        np.testing.assert_allclose(g, g_ref, atol=1e-10)


def test_parameter_broadcasting_is_the_batch():
    dev = qml.device("qgail.qubit", wires=2)

    @qml.qnode(dev, diff_method="adjoint")
    def f(x, w):
        qml.RX(x, wires=0)
        qml.RY(w, wires=1)
        qml.CNOT(wires=[0, 1])
        qml.CRY(x, wires=[1, 0])
        return qml.expval(qml.PauliZ(0) @ qml.PauliZ(1)), qml.expval(qml.PauliX(0))

    ref = qml.QNode(f.func, qml.device("default.qubit", wires=2), diff_method="backprop")
    x = pnp.array([0.1, 0.7, -1.3, 2.2], requires_grad=True)
    w = pnp.array(0.4, requires_grad=True)
    np.testing.assert_allclose(np.array(f(x, w)), np.array(ref(x, w)), atol=1e-12)
    cost = lambda qn: lambda x, w: pnp.sum(qn(x, w)[0] * pnp.arange(1, 5)) + pnp.sum(qn(x, w)[1])  # noqa: E731
    gx, gw = qml.grad(cost(f))(x, w)
    rx, rw = qml.grad(cost(ref))(x, w)
    np.testing.assert_allclose(gx, rx, atol=1e-10)
    np.testing.assert_allclose(gw, rw, atol=1e-10)


def test_one_structure_compiles_once_and_new_values_give_new_results():
    # The device keeps the compiled circuit of a structure and passes each call's angles as
    # its parameters (scalars) or inputs (broadcast): a stale value would show here.
    dev = qml.device("qgail.qubit", wires=2)

    def f(a, b):
        qml.RX(a, wires=0)
        qml.RY(b, wires=1)
        qml.CNOT(wires=[0, 1])
        qml.RZ(a, wires=1)
        return qml.expval(qml.PauliZ(0) @ qml.PauliX(1))

    ours = qml.QNode(f, dev, diff_method="adjoint")
    ref = qml.QNode(f, qml.device("default.qubit", wires=2), diff_method="backprop")
    for a, b in [(0.3, -1.1), (2.0, 0.4), (-0.7, 3.0)]:
        a, b = pnp.array(a, requires_grad=True), pnp.array(b, requires_grad=True)
        np.testing.assert_allclose(ours(a, b), ref(a, b), atol=1e-12)
        np.testing.assert_allclose(qml.grad(ours)(a, b), qml.grad(ref)(a, b), atol=1e-10)
    assert kept(dev) == {"Circuit": 1, "Template": 1}
    # A broadcast angle is another structure (an input column instead of a parameter); the
    # same structure at another batch size reuses it.
    for rows in (3, 5):
        x = pnp.array(np.linspace(-1.0, 1.0, rows), requires_grad=False)
        np.testing.assert_allclose(ours(x, pnp.array(0.2)), ref(x, pnp.array(0.2)),
                                   atol=1e-12)
    assert kept(dev) == {"Circuit": 2, "Template": 2}


def kept(dev):
    """What the device's cache holds: compiled circuits and tape templates, by kind."""
    return dict(Counter(type(v).__name__ for v in dev._circuits.values()))


def test_a_template_checks_each_tapes_batch():
    # Broadcast angles of different lengths are refused on a kept template's path too.
    from pennylane.exceptions import DeviceError
    from qgail.pennylane_tape import compile_tape

    def tape(a, b):
        return qml.tape.QuantumScript([qml.RX(np.asarray(a), 0), qml.RY(np.asarray(b), 0)],
                                      [qml.expval(qml.PauliZ(0))])

    cache = {}
    first = compile_tape(tape([0.1, 0.2], [0.3, 0.4]), [0], cache)
    again = compile_tape(tape([0.5, 0.6, 0.7], [0.8, 0.9, 1.0]), [0], cache)
    assert first.circuit is again.circuit and again.batch == 3
    np.testing.assert_array_equal(again.inputs, [[0.5, 0.8], [0.6, 0.9], [0.7, 1.0]])
    with pytest.raises(DeviceError, match="the batch size is 2"):
        compile_tape(tape([0.1, 0.2], [0.3, 0.4, 0.5]), [0], cache)


def test_a_variational_classifier_trains_as_on_default_qubit():
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (16, 2))
    y = np.where(np.sum(x**2, 1) < 0.5, 1.0, -1.0)

    def make(name, diff):
        @qml.qnode(qml.device(name, wires=2), diff_method=diff)
        def circuit(w, xi):
            for layer in range(2):
                qml.RY(xi[0], wires=0)
                qml.RY(xi[1], wires=1)
                qml.Rot(*w[layer, 0], wires=0)
                qml.Rot(*w[layer, 1], wires=1)
                qml.CNOT(wires=[0, 1])
            return qml.expval(qml.PauliZ(0))
        return circuit

    def train(circuit):
        w = pnp.array(np.random.default_rng(1).normal(0, 0.5, (2, 2, 3)), requires_grad=True)
        opt = qml.GradientDescentOptimizer(0.2)
        cost = lambda w: sum((circuit(w, xi) - yi) ** 2 for xi, yi in zip(x, y)) / len(y)  # noqa: E731
        for _ in range(5):
            w = opt.step(cost, w)
        return np.array(w), float(cost(w))

    for diff in ("adjoint", "best"):
        w, c = train(make("qgail.qubit", diff))
        w_ref, c_ref = train(make("default.qubit", "backprop"))
        np.testing.assert_allclose(w, w_ref, atol=1e-10)
        assert abs(c - c_ref) < 1e-10


def state_ops(x):
    qml.StatePrep(np.array([0.6, 0.0, 0.0, 0.8j]), wires=[0, 1])  # a prepared start
    qml.RX(x[0], wires=0)
    qml.CRY(x[1], wires=[0, 2])
    qml.Hadamard(wires=1)
    qml.Rot(0.3, x[2], -0.7, wires=2)
    qml.QubitUnitary(qml.matrix(qml.IsingXY(0.4, wires=[1, 2])), wires=[1, 2])


def test_state_measurements_match_default_qubit():
    """probs, state (global phase included), density matrices and a Hermitian expectation,
    by PennyLane's measurement functions on qgail's state; broadcast too."""
    def circuit(x):
        state_ops(x)
        return (qml.probs(wires=[0, 2]), qml.state(), qml.density_matrix(wires=[1]),
                qml.expval(qml.Hermitian(np.diag([1.0, 2.0]), wires=1)),
                qml.expval(qml.PauliZ(0) @ qml.PauliX(1)))
    x = np.array([0.4, -1.1, 0.8])
    xb = np.stack([x, [1.0, 0.2, -0.3], [-2.0, 0.5, 3.0]], axis=1)
    for arg in (x, xb):
        want = qml.QNode(circuit, qml.device("default.qubit", wires=3))(arg)
        got = qml.QNode(circuit, qml.device("qgail.qubit", wires=3))(arg)
        for w, g in zip(want, got):
            np.testing.assert_allclose(np.asarray(g), np.asarray(w), atol=1e-12)


def test_wire_labels_and_no_device_wires():
    """Arbitrary wire labels map onto qgail's qubits in the device's order; a device made
    without wires takes the tape's."""
    def circuit():
        qml.RY(0.7, wires="a")
        qml.CNOT(wires=["a", 7])
        return qml.probs(wires=[7]), qml.expval(qml.PauliZ("a"))
    for wires in (["a", 7], [7, "a"]):
        want = qml.QNode(circuit, qml.device("default.qubit", wires=wires))()
        got = qml.QNode(circuit, qml.device("qgail.qubit", wires=wires))()
        for w, g in zip(want, got):
            np.testing.assert_allclose(np.asarray(g), np.asarray(w), atol=1e-12)
    got = qml.QNode(circuit, qml.device("qgail.qubit"))()
    np.testing.assert_allclose(got[0], [np.cos(0.35) ** 2, np.sin(0.35) ** 2], atol=1e-12)


def shot_circuit(x):
    qml.RX(x, wires=0)
    qml.CNOT(wires=[0, 1])
    return (qml.sample(wires=[0, 1]), qml.counts(wires=[0]), qml.expval(qml.PauliZ(0)),
            qml.probs(wires=[1]), qml.var(qml.PauliX(0)))


def test_shots_are_seeded_and_estimate_the_exact_values():
    shots = 20000
    run = lambda seed: qml.set_shots(  # noqa: E731
        qml.QNode(shot_circuit, qml.device("qgail.qubit", wires=2, seed=seed)), shots=shots)(0.9)
    a, b, c = run(5), run(5), run(6)
    assert np.array_equal(a[0], b[0]) and not np.array_equal(a[0], c[0])
    samples, counts, z, p1, vx = a
    assert samples.shape == (shots, 2) and np.all(samples[:, 0] == samples[:, 1])
    assert sum(counts.values()) == shots
    p = np.sin(0.45) ** 2  # P(qubit 0 = 1)
    sd = np.sqrt(p * (1 - p) / shots)
    assert abs(z - np.cos(0.9)) < 5 * 2 * sd
    assert abs(p1[1] - p) < 5 * sd
    assert abs(vx - 1.0) < 0.05  # ⟨X⟩ = 0 on a Z-basis mixture


def test_shot_gradients_use_parameter_shift():
    """With shots, "best" differentiates by the parameter-shift rule on the device's own
    shot estimates: near the exact derivative, and seeded."""
    def f(x):
        qml.RX(x, wires=0)
        return qml.expval(qml.PauliZ(0))
    def grad(seed):
        dev = qml.device("qgail.qubit", wires=1, seed=seed)
        node = qml.set_shots(qml.QNode(f, dev, diff_method="best"), shots=20000)
        return qml.grad(node)(pnp.array(0.7, requires_grad=True))
    g = grad(3)
    assert g == grad(3)
    assert abs(g + np.sin(0.7)) < 0.05


def test_refusals_name_the_problem():
    dev = qml.device("qgail.qubit", wires=1)

    @qml.qnode(dev, diff_method="adjoint")
    def probs(x):
        qml.RX(x, wires=0)
        return qml.probs(wires=0)

    with pytest.raises(Exception, match="adjoint"):
        qml.jacobian(probs)(pnp.array(0.3, requires_grad=True))


def test_a_qnode_becomes_a_qgail_circuit():
    from qgail.pennylane_tape import circuit_from_qnode

    @qml.qnode(qml.device("default.qubit", wires=3))
    def f(w, x):
        qml.Rot(w[0], w[1], w[2], wires=0)
        qml.PhaseShift(w[3], wires=1)
        qml.Hadamard(wires=2)
        qml.RY(x, wires=1)
        qml.CRX(w[4], wires=[1, 2])
        qml.IsingXX(w[5], wires=[0, 2])
        qml.S(wires=0)
        return (qml.expval(qml.PauliZ(0) @ qml.PauliY(2)),
                qml.expval(0.5 * qml.PauliX(1) - 2.0 * qml.PauliZ(2)))

    w = np.array([0.3, -1.2, 0.8, 0.5, 1.7, -0.4])
    x = np.array([0.1, 0.9, -2.0, 3.0])
    circuit, params, inputs = circuit_from_qnode(f, w, x)
    assert inputs.shape[0] == 4 and circuit.num_outputs == 2
    got = circuit.expval(params, inputs)
    np.testing.assert_allclose(got, np.stack(f(w, x), axis=1), atol=1e-12)
    # Without broadcasting: one row, the angles all parameters.
    circuit, params, inputs = circuit_from_qnode(f, w, 0.25)
    assert inputs.shape == (1, 0)
    np.testing.assert_allclose(circuit.expval(params, inputs)[0], f(w, 0.25), atol=1e-12)

    @qml.qnode(qml.device("default.qubit", wires=1))
    def g(a):
        qml.RX(a, wires=0)
        return qml.probs(wires=0)

    with pytest.raises(ValueError, match="expectation values"):
        circuit_from_qnode(g, 0.3)


# The gates qgail runs without decomposing them (beyond RX, RY, RZ, Hadamard, PauliX, CZ,
# CNOT and IsingZZ), as the device's tape names them.
NAMED = ["Rot", "PhaseShift", "PauliY", "PauliZ", "S", "T", "Adjoint(S)", "Adjoint(T)", "CRX",
         "CRY", "CRZ", "IsingXX", "IsingYY", "QubitUnitary"]
U1 = qml.matrix(qml.Rot(0.3, -1.1, 0.8, wires=0)) * np.exp(0.2j)
U2 = qml.matrix(qml.prod(qml.CRX(1.3, wires=[1, 0]), qml.RY(0.4, wires=0)), wire_order=[0, 1])


def named_gates(w, x):
    qml.RY(0.4, wires=0)
    qml.Hadamard(wires=2)
    qml.Rot(w[0], w[1], w[2], wires=1)
    qml.PhaseShift(w[3], wires=0)
    qml.PauliY(2)
    qml.PauliZ(1)
    qml.S(0)
    qml.T(2)
    qml.adjoint(qml.S(1))
    qml.adjoint(qml.T(0))
    qml.CRX(w[4], wires=[0, 1])
    qml.CRY(w[5], wires=[2, 0])
    qml.CRZ(x, wires=[1, 2])
    qml.IsingXX(w[6], wires=[0, 2])
    qml.IsingYY(w[7], wires=[1, 0])
    qml.QubitUnitary(U1, wires=2)
    qml.QubitUnitary(U2, wires=[2, 1])
    qml.RX(w[8], wires=1)
    h = qml.Hamiltonian([0.7, -0.4], [qml.PauliZ(0), qml.PauliY(0) @ qml.PauliX(2)])
    return qml.expval(h), qml.expval(qml.PauliX(1) @ qml.PauliZ(2))


@pytest.mark.parametrize("broadcast", [False, True])
def test_named_gates_run_natively_and_match_default_qubit(broadcast):
    ours = qml.QNode(named_gates, qml.device("qgail.qubit", wires=3), diff_method="adjoint")
    ref = qml.QNode(named_gates, qml.device("default.qubit", wires=3), diff_method="backprop")
    w = pnp.array([0.3, -1.2, 2.1, 0.7, -0.4, 1.9, 0.6, -2.2, 0.35], requires_grad=True)
    x = pnp.array([0.5, -1.1, 2.4] if broadcast else 0.8, requires_grad=True)
    # The device runs the gates as they are: none is decomposed.
    (tape,), _ = qml.workflow.construct_batch(ours, level="device")(w, x)
    names = [op.name for op in tape.operations]
    assert set(NAMED) <= set(names), names
    assert len(names) == 18, names
    np.testing.assert_allclose(np.array(ours(w, x)), np.array(ref(w, x)), atol=1e-10)

    def cost(f):
        return lambda w, x: pnp.sum(qml.math.stack(f(w, x)) * pnp.array([[1.0], [-0.6]]))
    gw, gx = qml.grad(cost(ours), argnums=[0, 1])(w, x)
    rw, rx = qml.grad(cost(ref), argnums=[0, 1])(w, x)
    np.testing.assert_allclose(gw, rw, atol=1e-10)
    np.testing.assert_allclose(gx, rx, atol=1e-10)


def test_a_trainable_unitary_is_refused_by_the_adjoint_gradient():
    dev = qml.device("qgail.qubit", wires=1)

    @qml.qnode(dev, diff_method="adjoint")
    def f(u):
        qml.QubitUnitary(u, wires=0)
        return qml.expval(qml.PauliZ(0))
    with pytest.raises(Exception, match="QubitUnitary's matrix"):
        qml.jacobian(f)(pnp.array(U1, requires_grad=True))
