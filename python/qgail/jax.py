"""qgail's circuits as JAX functions: ``expval(circuit, params, inputs)`` is qgail's
batched expectation values with qgail's vector-Jacobian product as its ``jax.custom_vjp``,
called through ``jax.pure_callback``, so it works under ``jax.jit``, ``jax.grad`` and
``jax.vmap`` (a vmapped call runs the callback once per mapped slice).

    import jax, jax.numpy as jnp, qgail, qgail.jax
    jax.config.update("jax_enable_x64", True)      # qgail computes in float64
    c = qgail.Circuit({"qubits": 2, "layers": 2, "observables": ["Z0 Z1"]})
    loss = lambda p, x: jnp.sum(qgail.jax.expval(c, p, x) ** 2)
    g = jax.jit(jax.grad(loss))(jnp.asarray(c.params), jnp.ones((8, 2)))

JAX is not a dependency of the package: this module needs it installed. Without
``jax_enable_x64`` the results are rounded to float32, JAX's default.
"""

import functools

import jax
import jax.numpy as jnp
import numpy as np

from . import Circuit

__all__ = ["expval"]


def _host(x):
    return np.asarray(x, dtype=np.float64)


def _out(x, dtype):
    return np.ascontiguousarray(x).astype(dtype, copy=False)


def _forward(circuit, params, inputs, keep):
    b, k = inputs.shape[0], circuit.num_outputs
    dtype = jnp.result_type(params, inputs, float)
    shape = jax.ShapeDtypeStruct((b, k), dtype)

    def host(p, x):
        return _out(circuit.expval(_host(p), _host(x), keep=keep), dtype)

    return jax.pure_callback(host, shape, params, inputs)


@functools.partial(jax.custom_vjp, nondiff_argnums=(0,))
def _expval(circuit, params, inputs):
    return _forward(circuit, params, inputs, False)


def _expval_fwd(circuit, params, inputs):
    # The circuit keeps this forward pass for the backward one (used only if the values
    # match, so an out-of-order callback recomputes instead of going wrong).
    return _forward(circuit, params, inputs, True), (params, inputs)


def _expval_bwd(circuit, residual, g):
    params, inputs = residual
    shapes = (jax.ShapeDtypeStruct(params.shape, params.dtype),
              jax.ShapeDtypeStruct(inputs.shape, inputs.dtype))

    def host(p, x, gh):
        dp, dx = circuit.vjp(_host(p), _host(x), _host(gh))
        return _out(dp, params.dtype), _out(dx, inputs.dtype)

    return jax.pure_callback(host, shapes, params, inputs, g)


_expval.defvjp(_expval_fwd, _expval_bwd)


def expval(circuit, params, inputs=None):
    """Expectation values ``[B, K]`` of ``circuit`` (a :class:`qgail.Circuit` or a spec it
    accepts) for ``params`` ``[P]`` and ``inputs`` ``[B, n_inputs]``; one row
    ``[n_inputs]`` gives ``[K]``, and a circuit without inputs takes ``inputs=None``.
    Differentiable in both by reverse mode (first derivatives)."""
    if not isinstance(circuit, Circuit):
        circuit = Circuit(circuit)
    params = jnp.asarray(params)
    if params.shape != (circuit.num_params,):
        raise ValueError(f"params: expected shape ({circuit.num_params},), got {params.shape}")
    ni = circuit.num_inputs
    if inputs is None:
        if ni:
            raise ValueError(f"inputs: the circuit reads {ni} inputs per row")
        return _expval(circuit, params, jnp.zeros((1, 0), params.dtype))[0]
    inputs = jnp.asarray(inputs)
    one = inputs.ndim == 1
    rows = inputs[None, :] if one else inputs
    if rows.ndim != 2 or rows.shape[1] != ni:
        raise ValueError(f"inputs: expected shape [B, {ni}], got {list(inputs.shape)}")
    h = _expval(circuit, params, rows)
    return h[0] if one else h
