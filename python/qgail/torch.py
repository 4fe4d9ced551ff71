"""qgail's circuits as PyTorch modules: the forward pass is qgail's batched expectation
values, the backward pass qgail's vector-Jacobian product (the adjoint method, or the
circuit's own gradient method), so a circuit trains inside any PyTorch model.

    import torch, qgail, qgail.torch
    layer = qgail.torch.QuantumLayer({"qubits": 4, "layers": 3, "observables": ["Z0", "Z1"]})
    h = layer(torch.rand(32, 4))          # [32, 2], differentiable in the inputs and weights

PyTorch is not a dependency of the package: this module needs it installed. The simulator
computes in float64 on the CPU; results come back in the inputs' dtype and device.
"""

import numpy as np
import torch

from . import Circuit


def _circuit(circuit):
    if isinstance(circuit, Circuit):
        return circuit
    return Circuit(circuit)


def _numpy(t):
    return t.detach().to("cpu", torch.float64).numpy()


class CircuitFunction(torch.autograd.Function):
    """``CircuitFunction.apply(circuit, params, inputs)``: the expectation values
    ``[B, K]`` of ``circuit`` for parameters ``[P]`` and inputs ``[B, n_inputs]``, with
    qgail's VJP as the backward pass (first derivatives only)."""

    @staticmethod
    def forward(ctx, circuit, params, inputs):
        ctx.circuit = circuit
        ctx.save_for_backward(params, inputs)
        # Keep the forward pass for the backward one when a gradient will be asked for.
        keep = any(ctx.needs_input_grad[1:])
        h = circuit.expval(_numpy(params), _numpy(inputs), keep=keep)
        return torch.from_numpy(h).to(device=inputs.device, dtype=inputs.dtype)

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad_h):
        params, inputs = ctx.saved_tensors
        dp, dx = ctx.circuit.vjp(_numpy(params), _numpy(inputs), _numpy(grad_h))
        dp = torch.from_numpy(dp).to(device=params.device, dtype=params.dtype)
        dx = torch.from_numpy(np.ascontiguousarray(dx)).to(device=inputs.device,
                                                           dtype=inputs.dtype)
        return None, dp, dx


class QuantumLayer(torch.nn.Module):
    """A qgail circuit as an ``nn.Module``: ``forward(x)`` maps inputs ``[B, n_inputs]``
    (or one row ``[n_inputs]``) to the expectation values ``[B, K]`` (or ``[K]``).

    ``circuit`` is a :class:`qgail.Circuit` or anything it accepts (a spec dict, a TOML or
    JSON path). The circuit's parameters become the module's ``weight``, initialised to the
    spec's values (or to ``init``). A circuit without inputs takes ``forward()`` and
    returns ``[K]``."""

    def __init__(self, circuit, init=None, dtype=torch.float64):
        super().__init__()
        self.circuit = _circuit(circuit)
        w = self.circuit.params if init is None else np.asarray(init, dtype=np.float64)
        if w.shape != (self.circuit.num_params,):
            raise ValueError(f"init: expected {self.circuit.num_params} parameters, "
                             f"got shape {tuple(w.shape)}")
        self.weight = torch.nn.Parameter(torch.tensor(w, dtype=dtype))

    def forward(self, x=None):
        ni = self.circuit.num_inputs
        if x is None:
            if ni:
                raise ValueError(f"inputs: the circuit reads {ni} inputs per row")
            x = torch.zeros((1, 0), dtype=self.weight.dtype, device=self.weight.device)
            return CircuitFunction.apply(self.circuit, self.weight, x)[0]
        if not isinstance(x, torch.Tensor):
            raise TypeError(f"inputs: expected a torch.Tensor, got {type(x).__name__}")
        one = x.dim() == 1
        rows = x[None, :] if one else x
        if rows.dim() != 2 or rows.shape[1] != ni:
            raise ValueError(f"inputs: expected shape [B, {ni}], got {list(x.shape)}")
        h = CircuitFunction.apply(self.circuit, self.weight, rows)
        return h[0] if one else h

    def extra_repr(self):
        c = self.circuit
        return (f"qubits={c.num_qubits}, params={c.num_params}, inputs={c.num_inputs}, "
                f"outputs={c.num_outputs}, method={c.method!r}")
