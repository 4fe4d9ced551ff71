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


# How many compiled circuits and tape templates a cache keeps.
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
    each a scalar or one value per broadcast row (that the rows agree is :func:`_fill`'s
    check)."""
    angles = []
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
            if a.ndim > 1:
                raise DeviceError(f"qgail.qubit: {op.name} has parameters of shape {a.shape}; "
                                  "an angle is a scalar or one value per broadcast row")
            row.append(a)
        angles.append(row)
    return angles


# A tape's structure compiled once: the circuit and where each of its values sits in the
# tape (an operation's index and the index in its ``data``), so that a tape of the same
# gates, wires and measurements with other angles needs only its values read.
Template = namedtuple("Template", [
    "circuit",      # the qgail.Circuit
    "param_slots",  # (operation, data index) of each circuit parameter
    "input_slots",  # ... and of each input column
    "phase_slots",  # the operations that are a GlobalPhase
    "par_owner", "in_owner", "outputs", "fixed",  # as in Compiled
])


def compile_tape(tape, wires, circuits=None):
    """The tape (native gates only, see the module docs) on ``wires`` as a :class:`Compiled`;
    ``circuits``, a dict, keeps compiled circuits and tape templates by structure across
    calls, so that a tape like one seen before has only its angles read."""
    index = {w: i for i, w in enumerate(wires)}
    measured = _measured(tape, index)
    if circuits is None:
        return _fill(_template(tape, index, measured, None), tape)
    key = ("tape", tuple(wires), _structure(tape), measured)
    t = circuits.get(key)
    if t is None:
        t = _template(tape, index, measured, circuits)
        _keep(circuits, key, t)
    return _fill(t, tape)


def _measured(tape, index):
    """Per measurement: ``None`` where it is taken from the state (with shots, or not a
    Pauli expectation or variance), else its kind and observable text."""
    out = []
    for m in tape.measurements:
        if tape.shots or not fast_measurement(m):
            out.append(None)
        else:
            kind = "var" if isinstance(m, VarianceMP) else "expval"
            out.append((kind, pauli_text(m.obs.pauli_rep, index)))
    return tuple(out)


def _ndim(d):
    """The rank of a parameter (any array type has ``ndim``; a Python number is a scalar)."""
    n = getattr(d, "ndim", None)
    if n is not None:
        return n
    return 0 if isinstance(d, (float, int)) else qml.math.ndim(d)


def _structure(tape):
    """What the compiled circuit depends on besides the measurements: each operation's name,
    wires and its parameters' ranks (a scalar angle is a parameter, a broadcast one an
    input), and a ``QubitUnitary``'s matrix."""
    ops = []
    for op in tape.operations:
        if op.name == "QubitUnitary":
            m = np.asarray(qml.math.toarray(op.data[0]), dtype=np.complex128)
            ops.append((op.name, op.wires.labels, m.shape, m.tobytes()))
        else:
            ops.append((op.name, op.wires.labels, tuple(_ndim(d) for d in op.data)))
    return tuple(ops)


def _template(tape, index, measured, circuits):
    """The tape's :class:`Template`: its gates as a qgail circuit spec, compiled (or taken
    from ``circuits``), with where each angle is read from."""
    angles = _angles(tape)  # validates the parameters' ranks
    gates, input_slots, in_owner, param_slots, par_owner, phase_slots = [], [], [], [], [], []
    param = 0
    fixed = []  # the tape's parameters that are a gate's constant matrix
    for i, (op, data) in enumerate(zip(tape.operations, angles)):
        n = len(op.data)
        if op.name == "GlobalPhase":
            # exp(−iφ) on the whole state: no expectation sees it, the state does.
            phase_slots.append(i)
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
                specs.append({"param": len(param_slots)})
                param_slots.append((i, k))
                par_owner.append(param + k)
            else:
                specs.append({"input": len(input_slots)})
                input_slots.append((i, k))
                in_owner.append(param + k)
        if n_angles == 1:
            g.update(specs[0])
        elif n_angles > 1:
            g["angles"] = specs
        gates.append(g)
        param += n
    observables, outputs = [], []
    for m, meas in zip(tape.measurements, measured):
        if meas is None:
            outputs.append(("state",))
        elif meas[0] == "var":
            square = m.obs.pauli_rep @ m.obs.pauli_rep
            outputs.append(("var", len(observables), len(observables) + 1))
            observables += [meas[1], pauli_text(square, index)]
        else:
            outputs.append(("expval", len(observables)))
            observables.append(meas[1])
    circuit = _circuit(max(len(index), 1), gates, observables, len(param_slots),
                       len(input_slots), circuits)
    return Template(circuit, param_slots, input_slots, phase_slots, par_owner, in_owner,
                    outputs, fixed)


def _fill(t, tape):
    """The :class:`Compiled` of ``tape`` from its template: its angles read, its batch
    checked."""
    ops = tape.operations
    params = [float(angle_array(ops[i].data[k])) for i, k in t.param_slots]
    columns = [(i, angle_array(ops[i].data[k])) for i, k in t.input_slots]
    phases = [(i, angle_array(ops[i].data[0])) for i in t.phase_slots]
    batch = None
    for i, a in columns + phases:
        if a.ndim == 1:
            if batch not in (None, a.shape[0]):
                raise DeviceError(f"qgail.qubit: {ops[i].name} has parameters of shape "
                                  f"{a.shape}; the batch size is {batch}")
            batch = a.shape[0]
    rows = 1 if batch is None else batch
    phase = np.zeros(rows)
    for _, a in phases:
        phase = phase + np.broadcast_to(a, (rows,))
    inputs = (np.stack([a for _, a in columns], axis=1) if columns
              else np.zeros((rows, 0)))
    params = np.asarray(params, dtype=np.float64) if params else None
    return Compiled(t.circuit, params, np.ascontiguousarray(inputs), t.par_owner, t.in_owner,
                    batch, t.outputs, phase, t.fixed)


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
        _keep(circuits, key, circuit)
    return circuit


def _keep(cache, key, value):
    """``cache[key] = value``, the cache emptied first when it holds :data:`CIRCUITS_KEPT`."""
    if len(cache) >= CIRCUITS_KEPT:
        cache.clear()
    cache[key] = value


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
