"""qgail's circuits inside PyTorch and JAX (``qgail.torch``, ``qgail.jax``), and circuits
from OpenQASM (``Circuit.from_qasm``). The gradients are checked against finite
differences by each framework's own checker; the PyTorch tests skip where torch is not
installed (it is too large for CI), the JAX ones where jax is not."""

import numpy as np
import pytest

import qgail

SPEC = {"qubits": 3, "layers": 2, "observables": ["Z0 Z1", "X2", "Y0 Z2"]}


def data(n=24, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, size=(n, 3))


# --- OpenQASM ---------------------------------------------------------------------------

QASM = """OPENQASM 2.0;
include "qelib1.inc";
// observable 0: Z0 Z1
qreg q[2];
h q[0];
ry(0.3) q[0];
cx q[0],q[1];
rzz(-0.7) q[0],q[1];
rx(1.1) q[1];
"""


def test_from_qasm_fixed_and_trainable_agree_at_the_programs_angles():
    fixed = qgail.Circuit.from_qasm(QASM)
    free = qgail.Circuit.from_qasm(QASM, observables=["Z0 Z1", "X1"], trainable=True)
    assert (fixed.num_params, fixed.num_inputs, fixed.num_outputs) == (0, 0, 1)
    assert free.num_params == 3 and free.num_outputs == 2
    np.testing.assert_allclose(free.params, [0.3, -0.7, 1.1])
    h_fixed = fixed.expval(None)
    h_free = free.expval(None)
    np.testing.assert_allclose(h_fixed[0, 0], h_free[0, 0], atol=1e-14)
    # The exported program reads back as the same circuit.
    again = qgail.Circuit.from_qasm(free.to_qasm(None), observables=["Z0 Z1", "X1"])
    np.testing.assert_allclose(again.expval(None), h_free, atol=1e-12)


def test_from_qasm_errors_are_value_errors_naming_the_problem():
    with pytest.raises(ValueError, match="observable"):
        qgail.Circuit.from_qasm(QASM.replace("// observable 0: Z0 Z1\n", ""))
    with pytest.raises(ValueError, match="line"):
        qgail.Circuit.from_qasm("OPENQASM 2.0;\nqreg q[1];\nfoo q[0];\n", observables=["Z0"])


# --- PyTorch ----------------------------------------------------------------------------


def test_torch_layer_gradcheck_and_values():
    torch = pytest.importorskip("torch", reason="PyTorch is not installed")
    import qgail.torch as qt

    layer = qt.QuantumLayer(SPEC)
    x = torch.tensor(data(6), dtype=torch.float64, requires_grad=True)
    h = layer(x)
    np.testing.assert_array_equal(h.detach().numpy(),
                                  layer.circuit.expval(layer.circuit.params, data(6)))
    f = lambda w, x: qt.CircuitFunction.apply(layer.circuit, w, x)  # noqa: E731
    w = layer.weight.detach().clone().requires_grad_(True)
    assert torch.autograd.gradcheck(f, (w, x), eps=1e-6, atol=1e-7)
    assert layer(x[0]).shape == (3,)
    with pytest.raises(ValueError, match="inputs"):
        layer(torch.zeros(2, 5, dtype=torch.float64))


def test_torch_hybrid_classifier_learns():
    torch = pytest.importorskip("torch", reason="PyTorch is not installed")
    import qgail.torch as qt

    x, y = circle_data()
    torch.manual_seed(0)
    model = torch.nn.Sequential(qt.QuantumLayer(CLASSIFIER),
                                torch.nn.Linear(2, 2, dtype=torch.float64))
    opt = torch.optim.Adam(model.parameters(), lr=0.05)
    xt, yt = torch.tensor(x), torch.tensor(y)
    for _ in range(60):
        opt.zero_grad()
        loss = torch.nn.functional.cross_entropy(model(xt), yt)
        loss.backward()
        opt.step()
    acc = (model(xt).argmax(1) == yt).double().mean().item()
    assert acc >= 0.8, acc


# --- JAX --------------------------------------------------------------------------------


@pytest.fixture
def jax64():
    jax = pytest.importorskip("jax", reason="JAX is not installed")
    jax.config.update("jax_enable_x64", True)
    yield jax
    jax.config.update("jax_enable_x64", False)


def test_jax_expval_check_grads_under_jit(jax64):
    jax = jax64
    import jax.numpy as jnp
    from jax.test_util import check_grads

    import qgail.jax as qj

    c = qgail.Circuit(SPEC)
    p, x = jnp.asarray(c.params), jnp.asarray(data(5))
    np.testing.assert_array_equal(np.asarray(qj.expval(c, p, x)), c.expval(c.params, data(5)))
    f = jax.jit(lambda p, x: qj.expval(c, p, x))
    check_grads(f, (p, x), order=1, modes=["rev"], atol=1e-6, rtol=1e-6)
    g = jax.grad(lambda p: jnp.sum(qj.expval(c, p, x) ** 2))(p)
    assert g.shape == p.shape and bool(jnp.all(jnp.isfinite(g)))
    assert qj.expval(c, p, x[0]).shape == (3,)


def test_jax_hybrid_classifier_learns(jax64):
    jax = jax64
    import jax.numpy as jnp

    import qgail.jax as qj

    x, y = circle_data()
    c = qgail.Circuit(CLASSIFIER)
    key = jax.random.PRNGKey(0)
    params = {"q": jnp.asarray(c.params), "w": 0.1 * jax.random.normal(key, (2, 2)),
              "b": jnp.zeros(2)}

    def logits(ps, xs):
        return qj.expval(c, ps["q"], xs) @ ps["w"] + ps["b"]

    def loss(ps):
        lp = jax.nn.log_softmax(logits(ps, x))
        return -jnp.mean(lp[jnp.arange(len(y)), y])

    step = jax.jit(jax.value_and_grad(loss))
    m = jax.tree_util.tree_map(jnp.zeros_like, params)
    v = jax.tree_util.tree_map(jnp.zeros_like, params)
    for t in range(1, 61):  # Adam, lr 0.05
        _, g = step(params)
        m = jax.tree_util.tree_map(lambda m, g: 0.9 * m + 0.1 * g, m, g)
        v = jax.tree_util.tree_map(lambda v, g: 0.999 * v + 0.001 * g * g, v, g)
        params = jax.tree_util.tree_map(
            lambda p, m, v: p - 0.05 * (m / (1 - 0.9**t)) / (jnp.sqrt(v / (1 - 0.999**t)) + 1e-8),
            params, m, v)
    acc = float(jnp.mean(jnp.argmax(logits(params, x), 1) == y))
    assert acc >= 0.8, acc


# --- the classifier's data and circuit ----------------------------------------------------

# A data re-uploading circuit: two qubits, three layers, the input encoded before each.
CLASSIFIER = {"qubits": 2, "layers": 3, "observables": ["Z0", "Z1"], "convention": "encode-first",
              "params_seed": 1}


def circle_data(n=80, seed=3):
    """Points in [-1, 1]², class 1 inside the circle of radius 0.7 (34 of the 80: the
    larger class is 57.5 %, the accuracy of always guessing it)."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1.0, 1.0, size=(n, 2))
    y = (np.sum(x**2, axis=1) < 0.49).astype(np.int64)
    return x, y
