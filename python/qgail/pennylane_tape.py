"""PennyLane tapes as qgail circuits: what the ``qgail.qubit`` device runs, and a circuit a
user can take out of PennyLane (``circuit_from_tape``, ``circuit_from_qnode``).

A tape whose gates are all native to qgail (``RX``, ``RY``, ``RZ``, ``PhaseShift``, ``Rot``,
``IsingXX``, ``IsingYY``, ``IsingZZ``, ``CRX``, ``CRY``, ``CRZ``, ``Hadamard``, ``PauliX``,
``PauliY``, ``PauliZ``, ``S``, ``T`` and the adjoints of ``S`` and ``T``, ``CZ``, ``CNOT``,
``QubitUnitary`` on one or two wires; ``GlobalPhase`` and ``Identity`` change no
expectation) becomes one :class:`qgail.Circuit` with the same gates (qgail lowers them onto
its primitives when it builds the circuit): a gate angle shared by the whole batch (a
scalar) becomes a circuit parameter, in tape order (``Rot``'s three in its order); a
broadcast angle (one value per row) becomes an input column. A ``QubitUnitary``'s matrix is
a constant of the circuit (not differentiated). The simulator folds the batch-constant gates into each block once
per call, and the VJP with respect to parameters and inputs is the VJP with respect to the
tape's parameters (a parameter's derivative summed over the batch, an input's one per row).
"""

from collections import namedtuple

import numpy as np
import pennylane as qml
from pennylane.exceptions import DeviceError
from pennylane.measurements import ExpectationMP, VarianceMP

from . import Circuit

# PennyLane's names of the gates qgail simulates natively, with qgail's names and the
# number of angles (in the order of the operation's parameters); ``QubitUnitary`` (on one
# or two wires) carries its matrix instead.
NATIVE = {
    "RX": ("rx", 1), "RY": ("ry", 1), "RZ": ("rz", 1), "PhaseShift": ("p", 1),
    "Rot": ("rot", 3), "IsingXX": ("rxx", 1), "IsingYY": ("ryy", 1), "IsingZZ": ("rzz", 1),
    "CRX": ("crx", 1), "CRY": ("cry", 1), "CRZ": ("crz", 1),
    "Hadamard": ("h", 0), "PauliX": ("x", 0), "PauliY": ("y", 0), "PauliZ": ("z", 0),
    "S": ("s", 0), "T": ("t", 0), "Adjoint(S)": ("sdg", 0), "Adjoint(T)": ("tdg", 0),
    "CZ": ("cz", 0), "CNOT": ("cnot", 0), "QubitUnitary": ("unitary", 0),
}


def is_native(op):
    """Whether qgail runs ``op`` as it is: a gate of :data:`NATIVE` (a ``QubitUnitary`` on
    one or two wires with one matrix, not a broadcast stack of them)."""
    if op.name != "QubitUnitary":
        return op.name in NATIVE
    return len(op.wires) <= 2 and qml.math.ndim(op.data[0]) == 2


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
    "fixed",      # the tape's parameter indices that are constant matrices (QubitUnitary)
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
    """Each operation's parameters as arrays (a ``QubitUnitary``'s matrix left as it is),
    and the batch."""
    angles, batch = [], None
    for op in tape.operations:
        if op.name == "Identity" or not op.data:
            angles.append([])
            continue
        if op.name == "QubitUnitary":
            angles.append([np.asarray(qml.math.toarray(op.data[0]), dtype=np.complex128)])
            continue
        row = []
        for d in op.data:
            a = angle_array(d)
            if a.ndim > 1 or (a.ndim == 1 and batch not in (None, a.shape[0])):
                raise DeviceError(f"qgail.qubit: {op.name} has parameters of shape {a.shape}; "
                                  f"the batch size is {batch}")
            if a.ndim == 1:
                batch = a.shape[0]
            row.append(a)
        angles.append(row)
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
    fixed = []  # the tape's parameters that are a gate's constant matrix
    for op, data in zip(tape.operations, angles):
        n = len(op.data)
        if op.name == "GlobalPhase":
            # exp(−iφ) on the whole state: no expectation sees it, the state does.
            phase = phase + np.broadcast_to(data[0], (rows,))
        if op.name in ("GlobalPhase", "Identity"):
            param += n
            continue
        if not is_native(op):
            raise DeviceError(f"qgail.qubit: {op.name} is not a native gate; decompose the "
                              "tape first (the device's preprocess_transforms)")
        qgail_name, n_angles = NATIVE[op.name]
        g = {"gate": qgail_name, "qubits": [index[w] for w in op.wires]}
        if qgail_name == "unitary":
            g["matrix"] = [[[float(v.real), float(v.imag)] for v in row] for row in data[0]]
            fixed.append(param)
        specs = []
        for k, angle in enumerate(data[:n_angles]):
            # A scalar angle is a circuit parameter, a broadcast one an input column.
            if angle.ndim == 0:
                specs.append({"param": len(params)})
                params.append(float(angle))
                par_owner.append(param + k)
            else:
                specs.append({"input": len(columns)})
                columns.append(angle)
                in_owner.append(param + k)
        if n_angles == 1:
            g.update(specs[0])
        elif n_angles > 1:
            g["angles"] = specs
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
                    outputs, phase, fixed)


def _gate_key(g):
    """What identifies a gate of a spec: name, qubits, where its angles come from and its
    matrix."""
    angles = tuple((a.get("param"), a.get("input")) for a in g.get("angles", ()))
    matrix = tuple(v for row in g.get("matrix", ()) for e in row for v in e)
    return (g["gate"], tuple(g["qubits"]), g.get("param"), g.get("input"), angles, matrix)


def _circuit(qubits, gates, observables, num_params, num_inputs, circuits):
    """The compiled circuit of this structure (from ``circuits`` if it holds it)."""
    key = (qubits, tuple(_gate_key(g) for g in gates), tuple(observables), num_params,
           num_inputs)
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
