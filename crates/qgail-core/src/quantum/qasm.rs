//! OpenQASM 2.0 export of a circuit bound to one input, and a parser for the subset qgail
//! writes. Gates (qelib1.inc): rx, ry, rz, h, x, cz, cx, rzz. Qubit `q[i]` is qubit i (the
//! least significant bit, as in Qiskit). qelib1's `rzz(θ)` equals exp(−iθ Z⊗Z/2) up to a
//! global phase. The observables are listed in comments `// observable K: TEXT`, since
//! OpenQASM 2.0 has no measurement of Pauli strings; [`parse`] reads them back.
//!
//! The parser accepts: the `OPENQASM 2.0;` line, `include "qelib1.inc";`, one `qreg`,
//! any `creg`, `measure q[i] -> c[j];` (recorded, not simulated), `barrier` (ignored),
//! and the gates above on `q[i]` arguments, with angles written as expressions of
//! numbers, `pi`, `+ − * /` and parentheses. Anything else is an error naming its line.

use std::fmt::Write as _;

use super::circuit::Circuit;
use super::gates::Gate;
use super::QuantumError;

mod expr;
mod parse;

pub use parse::{parse, Program};

/// The circuit with every angle evaluated for `params` and the single input `inputs`.
pub fn to_qasm(c: &Circuit, params: &[f64], inputs: &[f64]) -> Result<String, QuantumError> {
    to_qasm_with_header(c, params, inputs, "")
}

/// [`to_qasm`] with `header` written as comment lines (`// ` + each line) after the
/// include line: e.g. a policy's readout weights, β and action rule. Header lines should
/// not start with `observable `, the marker [`parse`] reads observables from.
pub fn to_qasm_with_header(
    c: &Circuit,
    params: &[f64],
    inputs: &[f64],
    header: &str,
) -> Result<String, QuantumError> {
    let b = c.check_call(inputs, params)?;
    if b != 1 {
        return Err(QuantumError::Invalid(format!(
            "OpenQASM export binds exactly one input, got {b}"
        )));
    }
    let mut s = String::new();
    let n = c.num_qubits();
    let _ = writeln!(s, "OPENQASM 2.0;\ninclude \"qelib1.inc\";");
    for line in header.lines() {
        let _ = writeln!(s, "// {line}");
    }
    let _ = writeln!(
        s,
        "// qgail circuit: {n} qubits, {} parameters, input s = {inputs:?}",
        c.num_params()
    );
    for (k, o) in c.observables().iter().enumerate() {
        let _ = writeln!(s, "// observable {k}: {}", o.to_text(n));
    }
    let _ = writeln!(s, "qreg q[{n}];");
    for g in c.gates() {
        let theta = g.angle().map(|a| a.value(params, inputs));
        let _ = match (*g, theta) {
            (Gate::Rot { q, .. }, Some(t)) => writeln!(s, "{}({t:.17e}) q[{q}];", g.name()),
            (Gate::H(q) | Gate::X(q), _) => writeln!(s, "{} q[{q}];", g.name()),
            (Gate::Cz(a, b) | Gate::Cnot(a, b), _) => writeln!(s, "{} q[{a}],q[{b}];", g.name()),
            (Gate::Rzz(a, b, _), Some(t)) => writeln!(s, "rzz({t:.17e}) q[{a}],q[{b}];"),
            _ => unreachable!("rotation without angle"),
        };
    }
    Ok(s)
}
