"""PennyLane tapes as qgail circuits: what the ``qgail.qubit`` device runs, and a circuit a
user can take out of PennyLane (``circuit_from_tape``, ``circuit_from_qnode``).

A tape whose gates are all native to qgail (``RX``, ``RY``, ``RZ``, ``IsingZZ``,
``Hadamard``, ``PauliX``, ``CZ``, ``CNOT``; ``GlobalPhase`` and ``Identity`` change no
expectation) becomes one :class:`qgail.Circuit`: a gate angle shared by the whole batch (a
scalar) becomes a circuit parameter, in tape order; a broadcast angle (one value per row)
becomes an input column. The simulator folds the batch-constant gates into each block once
per call, and the VJP with respect to parameters and inputs is the VJP with respect to the
tape's parameters (a parameter's derivative summed over the batch, an input's one per row).
"""

from collections import namedtuple

import numpy as np
import pennylane as qml
from pennylane.exceptions import DeviceError
from pennylane.measurements import ExpectationMP, VarianceMP

from . import Circuit

# PennyLane's names of the gates qgail simulates natively, with qgail's names and whether
# the gate has an angle.
NATIVE = {
    "RX": ("rx", True), "RY": ("ry", True), "RZ": ("rz", True), "IsingZZ": ("rzz", True),
    "Hadamard": ("h", False), "PauliX": ("x", False), "CZ": ("cz", False),
    "CNOT": ("cnot", False),
}

# How many compiled circuits a cache keeps.
CIRCUITS_KEPT = 64

Compiled = namedtuple("Compiled", [
    "circuit",    # the qgail.Circuit
    "params",     # its parameters [P] (None without any)
    "inputs",     # its inputs [B, I] (B = 1 without broadcasting)
    "par_owner",  # the tape's parameter index of each circuit parameter
    "in_owner",   # ... and of each input column
    "batch",      # the broadcast batch size, None if not broadcast
    "outputs",    # per measurement: ("expval", k), ("var", k, k²) or ("state",)
    "phase",      # the global phase φ of each row: the state is exp(−iφ) times qgail's
])


def angle_array(d):
    """A gate's parameter as a float64 array (a plain float or NumPy value needs no
    interface dispatch: the execution pipeline has converted the tape to NumPy)."""
    if isinstance(d, (float, int)):
        return np.asarray(float(d))
    if type(d) is np.ndarray or isinstance(d, np.generic):
        return np.asarray(d, dtype=np.float64)
    return np.asarray(qml.math.toarray(d), dtype=np.float64)


def fast_measurement(m):
    """Analytic measurements qgail's fused kernels compute (and differentiate)."""
    return isinstance(m, (ExpectationMP, VarianceMP)) and m.obs is not None \
        and m.obs.pauli_rep is not None


def pauli_text(sentence, wire_index):
    """qgail's observable text of a PennyLane ``PauliSentence``."""
    terms = []
    for word, coeff in sentence.items():
        c = complex(qml.math.toarray(coeff))
        if abs(c.imag) > 1e-12:
            raise DeviceError(f"qgail.qubit: an observable's coefficient {c} is not real")
        factors = " ".join(f"{p}{wire_index[w]}" for w, p in sorted(
            word.items(), key=lambda wp: wire_index[wp[0]]))
        terms.append(f"{c.real!r}*{factors or 'I'}")
    return " + ".join(terms) if terms else "0.0*I"


def _angles(tape):
    """Each operation's first parameter as an array (None without one), and the batch."""
    angles, batch = [], None
    for op in tape.operations:
        if op.name == "Identity" or not op.data:
            angles.append(None)
            continue
        a = angle_array(op.data[0])
        if a.ndim > 1 or (a.ndim == 1 and batch not in (None, a.shape[0])):
            raise DeviceError(f"qgail.qubit: {op.name} has parameters of shape {a.shape}; "
                              f"the batch size is {batch}")
        if a.ndim == 1:
            batch = a.shape[0]
        angles.append(a)
    return angles, batch


def compile_tape(tape, wires, circuits=None):
    """The tape (native gates only, see the module docs) on ``wires`` as a :class:`Compiled`;
    ``circuits``, a dict, keeps compiled circuits by structure across calls."""
    index = {w: i for i, w in enumerate(wires)}
    angles, batch = _angles(tape)
    rows = 1 if batch is None else batch
    gates, columns, in_owner, params, par_owner = [], [], [], [], []
    phase = np.zeros(rows)
    param = 0
    for op, angle in zip(tape.operations, angles):
        n = len(op.data)
        if op.name == "GlobalPhase":
            # exp(−iφ) on the whole state: no expectation sees it, the state does.
            phase = phase + np.broadcast_to(angle, (rows,))
        if op.name in ("GlobalPhase", "Identity"):
            param += n
            continue
        if op.name not in NATIVE:
            raise DeviceError(f"qgail.qubit: {op.name} is not a native gate; decompose the "
                              "tape first (the device's preprocess_transforms)")
        qgail_name, has_angle = NATIVE[op.name]
        g = {"gate": qgail_name, "qubits": [index[w] for w in op.wires]}
        if has_angle and angle.ndim == 0:
            g["param"] = len(params)
            params.append(float(angle))
            par_owner.append(param)
        elif has_angle:
            g["input"] = len(columns)
            columns.append(angle)
            in_owner.append(param)
        gates.append(g)
        param += n
    observables, outputs = [], []
    for m in tape.measurements:
        if tape.shots or not fast_measurement(m):
            outputs.append(("state",))
            continue
        text = pauli_text(m.obs.pauli_rep, index)
        if isinstance(m, VarianceMP):
            square = m.obs.pauli_rep @ m.obs.pauli_rep
            outputs.append(("var", len(observables), len(observables) + 1))
            observables += [text, pauli_text(square, index)]
        else:
            outputs.append(("expval", len(observables)))
            observables.append(text)
    inputs = np.stack(columns, axis=1) if columns else np.zeros((rows, 0))
    circuit = _circuit(max(len(wires), 1), gates, observables, len(params), inputs.shape[1],
                       circuits)
    params = np.asarray(params, dtype=np.float64) if params else None
    return Compiled(circuit, params, np.ascontiguousarray(inputs), par_owner, in_owner, batch,
                    outputs, phase)


def _circuit(qubits, gates, observables, num_params, num_inputs, circuits):
    """The compiled circuit of this structure (from ``circuits`` if it holds it)."""
    key = (qubits, tuple((g["gate"], tuple(g["qubits"]), g.get("param"), g.get("input"))
                         for g in gates), tuple(observables), num_params, num_inputs)
    if circuits is not None and key in circuits:
        return circuits[key]
    spec = {"qubits": qubits,
            "gates": gates or [{"gate": "rz", "qubits": [0], "angle": 0.0}],
            "observables": observables or ["Z0"], "num_inputs": num_inputs,
            "num_params": num_params}
    circuit = Circuit(spec)
    if circuits is not None:
        if len(circuits) >= CIRCUITS_KEPT:
            circuits.clear()
        circuits[key] = circuit
    return circuit


def circuit_from_tape(tape, wires=None):
    """A PennyLane tape as a qgail circuit: ``(circuit, params, inputs)`` with
    ``circuit.expval(params, inputs)`` the tape's expectation values, one row per broadcast
    row (``[1, k]`` without broadcasting).

    The tape is first decomposed into qgail's gates by the ``qgail.qubit`` device's own
    preprocessing; each scalar gate angle of the decomposed tape becomes a parameter (in
    tape order), each broadcast angle an input column. The measurements must be
    expectation values of observables with a Pauli representation (Pauli words, sums,
    Hamiltonians); ``wires`` orders the qubits (default: the tape's wires).
    """
    from .pennylane import QgailQubit

    wires = qml.wires.Wires(wires if wires is not None else tape.wires)
    dev = QgailQubit(wires=wires)
    tapes, _ = dev.preprocess_transforms()((tape,))
    if len(tapes) != 1:
        raise ValueError(f"the tape decomposes into {len(tapes)} tapes; give one circuit")
    (t,) = tapes
    bad = [type(m).__name__ for m in t.measurements
           if not (isinstance(m, ExpectationMP) and fast_measurement(m))]
    if bad or not t.measurements:
        raise ValueError("a qgail circuit measures expectation values of Pauli observables; "
                         f"the tape measures {bad or 'nothing'}")
    if t.shots:
        raise ValueError("the tape has shots; a qgail circuit is analytic")
    c = compile_tape(t, wires)
    return c.circuit, c.params, c.inputs


def circuit_from_qnode(qnode, *args, **kwargs):
    """The circuit of ``qnode(*args, **kwargs)`` as in :func:`circuit_from_tape` (the QNode's
    device wires order the qubits)."""
    tape = qml.workflow.construct_tape(qnode)(*args, **kwargs)
    wires = qnode.device.wires
    return circuit_from_tape(tape, wires=wires if wires is not None else tape.wires)
