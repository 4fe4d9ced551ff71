"""``qml.device("qgail.qubit", wires=n, shots=None, seed=None)``: qgail's batched state-vector
simulator as a PennyLane device, with qgail's adjoint vector-Jacobian product as the device
gradient.

Every circuit is decomposed by PennyLane into the gates qgail simulates natively (``RX``,
``RY``, ``RZ``, ``PhaseShift``, ``Rot``, ``Hadamard``, ``PauliX``, ``PauliY``, ``PauliZ``,
``S``, ``T`` and their adjoints, ``CZ``, ``CNOT``, ``CRX``, ``CRY``, ``CRZ``, ``IsingXX``,
``IsingYY``, ``IsingZZ``, ``QubitUnitary`` on one or two wires; these are not decomposed; a
``GlobalPhase`` changes no expectation) and becomes a :class:`qgail.Circuit`
(``qgail.pennylane_tape``): scalar gate angles are its parameters and broadcast ones its
inputs, so a broadcast batch of parameters is qgail's batch dimension. The device keeps each structure's compiled circuit, so a
training loop compiles once.

Measurements, analytic (``shots=None``): ``expval`` and ``var`` of observables with a Pauli
representation (Pauli words, their sums and products, Hamiltonians) by qgail's fused kernels;
every other state measurement (``probs``, ``state``, ``density_matrix``, ``expval`` of a
``Hermitian``, ...) by PennyLane's own measurement functions on the final state qgail
computes (:meth:`qgail.Circuit.state`). With shots: ``sample``, ``counts``, ``probs``,
``expval`` and ``var``, drawn from that state by PennyLane's sampling functions with the
device's generator, ``numpy.random.default_rng(seed)``: the same seed gives the same
results. Differentiation: ``diff_method="adjoint"`` or ``"device"`` (qgail's adjoint VJP,
analytic ``expval``/``var`` only; ``"best"`` picks it), and PennyLane's own methods
(``"parameter-shift"``, ``"finite-diff"``, and ``"best"`` with shots) on top of ``execute``.
"""

from dataclasses import replace

import numpy as np
import pennylane as qml
from pennylane.devices import Device, ExecutionConfig
from pennylane.devices.preprocess import (
    decompose,
    validate_device_wires,
    validate_measurements,
)
from pennylane.exceptions import DecompositionUndefinedError, DeviceError
from pennylane.devices.qubit.simulate import measure_final_state
from pennylane.measurements import SampleMeasurement, StateMeasurement
from pennylane.transforms.core import CompilePipeline

from .pennylane_tape import compile_tape, fast_measurement, is_native

_GRADIENT_METHODS = ("adjoint", "device")


def _supported_op(op):
    return is_native(op) or op.name in ("GlobalPhase", "Identity")


def _analytic_measurement(m):
    return isinstance(m, StateMeasurement)


def _sample_measurement(m):
    return isinstance(m, SampleMeasurement)


def _decompose_one(op):
    """PennyLane's decomposition of ``op``; an operator without one but with a matrix (a
    ``BlockEncode``, say) becomes a ``QubitUnitary`` of that matrix, which qgail runs as it
    is on one or two wires and PennyLane decomposes into rotations and CNOTs on more."""
    if op.has_matrix and not _decomposes(op):
        return [qml.QubitUnitary(op.matrix(), wires=op.wires)]
    return op.decomposition()


def _decomposes(op):
    if not op.has_decomposition:
        return False
    try:
        op.decomposition()
    except DecompositionUndefinedError:
        return False
    return True


# How many built tapes a device keeps.
_BUILDS_KEPT = 64


class QgailQubit(Device):
    """qgail's state-vector simulator as a PennyLane device (see the module docs)."""

    name = "qgail.qubit"

    def __init__(self, wires=None, shots=None, seed=None):
        super().__init__(wires=wires, shots=shots)
        self._rng = np.random.default_rng(seed)
        # Built tapes (`execute_and_compute_vjp` builds the same tape objects twice; the
        # tape is kept with its build so that its id stays unique) and compiled
        # circuits by structure (gate names, wires, angle kinds, observables), so that a
        # training loop compiles its circuit once and the simulator keeps its preparations.
        self._builds = {}
        self._circuits = {}

    # --- configuration -------------------------------------------------------------------

    def setup_execution_config(self, config=None, circuit=None):
        config = config or ExecutionConfig()
        method = config.gradient_method
        shots = circuit is not None and bool(circuit.shots)
        if method == "best":
            method = "parameter-shift" if shots else "adjoint"
        device_grad = method in _GRADIENT_METHODS
        return replace(config, gradient_method=method,
                       use_device_gradient=device_grad,
                       use_device_jacobian_product=device_grad,
                       grad_on_execution=False)

    def preprocess_transforms(self, execution_config=None):
        program = CompilePipeline()
        # State preparations are decomposed too (into rotations, CNOTs and a global phase).
        program.add_transform(decompose, stopping_condition=_supported_op,
                              skip_initial_state_prep=False, decomposer=_decompose_one,
                              name=self.name)
        program.add_transform(validate_device_wires, self.wires, name=self.name)
        program.add_transform(validate_measurements,
                              analytic_measurements=_analytic_measurement,
                              sample_measurements=_sample_measurement, name=self.name)
        return program

    def supports_derivatives(self, execution_config=None, circuit=None):
        if circuit is not None and (circuit.shots or not all(
                fast_measurement(m) for m in circuit.measurements)):
            return False
        return execution_config is None or execution_config.gradient_method in _GRADIENT_METHODS

    def supports_vjp(self, execution_config=None, circuit=None):
        return self.supports_derivatives(execution_config, circuit)

    # --- execution -----------------------------------------------------------------------

    def execute(self, circuits, execution_config=None):
        # With the device's own gradient, the circuit keeps each forward pass for the
        # compute_vjp that follows (used only on the same values).
        keep = execution_config is not None and execution_config.use_device_jacobian_product
        results = tuple(self._run(tape, keep) for tape in circuits)
        if self.tracker.active:
            self.tracker.update(batches=1)
            self.tracker.record()
            for tape, r in zip(circuits, results):
                shots = tape.shots.total_shots
                self.tracker.update(executions=1, results=r,
                                    **({"shots": shots} if shots else {}))
                self.tracker.record()
        return results

    def compute_vjp(self, circuits, cotangents, execution_config=None):
        return tuple(self._vjp(tape, cot) for tape, cot in zip(circuits, cotangents))

    def execute_and_compute_vjp(self, circuits, cotangents, execution_config=None):
        return self.execute(circuits, execution_config), self.compute_vjp(
            circuits, cotangents, execution_config)

    # --- one tape ------------------------------------------------------------------------

    def _build(self, tape):
        """The tape as a qgail circuit (``pennylane_tape.compile_tape``), cached per tape
        object."""
        hit = self._builds.get(id(tape))
        if hit is not None and hit[0] is tape:
            return hit[1]
        built = compile_tape(tape, self._wires_of(tape), self._circuits)
        if len(self._builds) >= _BUILDS_KEPT:
            self._builds.clear()
        self._builds[id(tape)] = (tape, built)
        return built

    def _wires_of(self, tape):
        """The device's wires, or the tape's where the device was made without any."""
        return self.wires if self.wires is not None else tape.wires

    def _run(self, tape, keep=False):
        circuit, params, inputs, _, _, batch, outputs, phase, _ = self._build(tape)
        if any(o[0] == "state" for o in outputs):
            return self._measure_state(tape, circuit, params, inputs, batch, outputs, phase)
        h = circuit.expval(params, inputs, keep=keep)
        results = [self._fast_result(h, out, batch) for out in outputs]
        return results[0] if len(results) == 1 else tuple(results)

    @staticmethod
    def _fast_result(h, out, batch):
        if out[0] == "expval":
            r = h[:, out[1]]
        else:
            r = h[:, out[2]] - h[:, out[1]] ** 2
        return r[0] if batch is None else r

    def _measure_state(self, tape, circuit, params, inputs, batch, outputs, phase):
        """The tape's measurements on qgail's final state, by PennyLane's measurement and
        sampling functions (wires relabelled to the device's indices, the state's axes)."""
        wires = self._wires_of(tape)
        n = max(len(wires), 1)
        psi = circuit.state(params, inputs)  # [B, 2^n], qubit q = bit q
        psi = psi * np.exp(-1j * phase)[:, None]
        # PennyLane's axes are wires 0 … n−1, wire 0 the most significant: reverse qgail's.
        psi = psi.reshape((psi.shape[0],) + (2,) * n).transpose((0,) + tuple(range(n, 0, -1)))
        if batch is None:
            psi = psi[0]
        index = {w: i for i, w in enumerate(wires)}
        mapped = qml.tape.QuantumScript(
            [], [m.map_wires(index) for m in tape.measurements], shots=tape.shots)
        if tape.shots:
            return measure_final_state(mapped, psi, batch is not None, rng=self._rng)
        h = circuit.expval(params, inputs) if any(o[0] != "state" for o in outputs) else None
        results = []
        for m, out in zip(mapped.measurements, outputs):
            if out[0] == "state":
                results.append(measure_final_state(
                    mapped.copy(measurements=[m]), psi, batch is not None))
            else:
                results.append(self._fast_result(h, out, batch))
        return results[0] if len(results) == 1 else tuple(results)

    def _vjp(self, tape, cotangent):
        circuit, params, inputs, par_owner, in_owner, batch, outputs, _, fixed = \
            self._build(tape)
        # The forward pass is needed only for a variance's −2⟨H⟩ term.
        h = circuit.expval(params, inputs) if any(o[0] == "var" for o in outputs) else None
        cots = [cotangent] if len(outputs) == 1 else list(cotangent)
        rows = inputs.shape[0]
        cot_h = np.zeros((rows, circuit.num_outputs))
        for out, c in zip(outputs, cots):
            c = np.broadcast_to(np.asarray(qml.math.toarray(c), dtype=np.float64), (rows,))
            if out[0] == "expval":
                cot_h[:, out[1]] += c
            else:  # var = <H²> − <H>²
                cot_h[:, out[2]] += c
                cot_h[:, out[1]] -= 2.0 * h[:, out[1]] * c
        d_params, d_inputs = circuit.vjp(params, inputs, cot_h)
        # A scalar angle's derivative is summed over the batch (one value shared by every
        # row); a broadcast angle's is one per row.
        grads = {}
        for k, p in enumerate(par_owner):
            grads[p] = grads.get(p, 0.0) + d_params[k]
        for col, p in enumerate(in_owner):
            grads[p] = grads.get(p, 0.0) + d_inputs[:, col]
        n_op_params = sum(len(op.data) for op in tape.operations)
        values = None
        result = []
        for p in tape.trainable_params:
            if p >= n_op_params:
                raise DeviceError("qgail.qubit: cannot differentiate an observable's "
                                  "coefficients; mark them non-trainable")
            if p in fixed:
                raise DeviceError("qgail.qubit: cannot differentiate a QubitUnitary's matrix; "
                                  "mark it non-trainable or use diff_method='parameter-shift'")
            g = grads.get(p)
            if g is None:  # a parameter no gate angle reads (a global phase)
                values = values or tape.get_parameters(trainable_only=False)
                g = np.zeros(rows) if np.ndim(values[p]) == 1 else 0.0
            elif np.ndim(g) == 1 and batch is None:
                g = g[0]
            result.append(g)
        return tuple(result)
