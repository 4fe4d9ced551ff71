//! OpenQASM 2.0 export of a circuit bound to one input, and a parser for the subset qgail
//! writes. Gates (qelib1.inc): rx, ry, rz, h, x, y, z, s, sdg, t, tdg, cz, cx, rzz, rxx,
//! crx, cry, crz; a phase shift is written `u1`, a `Rot` and a one-qubit unitary `u3`
//! (both also read as `p`, `u2`), `ryy` (read, but not in qelib1.inc) as its exact
//! decomposition; a two-qubit unitary has no form and is an error. Qubit `q[i]` is qubit
//! i (the least significant bit, as in Qiskit). qelib1's `rzz(θ)` equals exp(−iθ Z⊗Z/2)
//! up to a global phase. The observables are listed in comments `// observable K: TEXT`, since
//! OpenQASM 2.0 has no measurement of Pauli strings; [`parse`] reads them back.
//!
//! The parser accepts: the `OPENQASM 2.0;` line, `include "qelib1.inc";`, one `qreg`,
//! any `creg`, `measure q[i] -> c[j];` (recorded, not simulated), `barrier` (ignored),
//! and the gates above on `q[i]` arguments, with angles written as expressions of
//! numbers, `pi`, `+ − * /` and parentheses. Anything else is an error naming its line.

use std::fmt::Write as _;

use super::circuit::Circuit;
use super::gates::{Angle, Axis, Gate};
use super::lower::lower;
use super::unitary::zyz;
use super::QuantumError;

mod expr;
mod gate;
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
    for (i, g) in c.gates().iter().enumerate() {
        let v = |a: Angle| a.value(params, inputs);
        let t = g.angle().map(v).unwrap_or(0.0);
        let qs = g.qubits();
        let on = match qs[..] {
            [q] => format!("q[{q}]"),
            [a, b] => format!("q[{a}],q[{b}]"),
            _ => unreachable!("a gate acts on one or two qubits"),
        };
        let _ = match *g {
            Gate::Rot { .. } | Gate::Rzz(..) | Gate::Controlled { .. } => {
                writeln!(s, "{}({t:.17e}) {on};", g.name())
            }
            Gate::Ising { axis: Axis::X, .. } => writeln!(s, "rxx({t:.17e}) {on};"),
            Gate::Ising { axis: Axis::Z, .. } => writeln!(s, "rzz({t:.17e}) {on};"),
            Gate::Ising { axis: Axis::Y, .. } => {
                // qelib1.inc has no ryy: write the primitives it is lowered onto.
                let _ = writeln!(s, "// ryy({t:.17e}) {on}, as its exact decomposition:");
                export_lowered(&mut s, g, params, inputs)
            }
            Gate::H(_) | Gate::X(_) | Gate::Fixed(..) | Gate::Cz(..) | Gate::Cnot(..) => {
                writeln!(s, "{} {on};", g.name())
            }
            Gate::Phase(..) => writeln!(s, "u1({t:.17e}) {on};"),
            // Rot(φ, θ, ω) = RZ(ω)·RY(θ)·RZ(φ) = u3(θ, ω, φ) up to a global phase.
            Gate::Euler {
                angles: [p, th, o], ..
            } => writeln!(s, "u3({:.17e},{:.17e},{:.17e}) {on};", v(th), v(o), v(p)),
            Gate::Unitary1 { ref m, .. } => {
                let (b, gm, d) = zyz(m);
                writeln!(s, "u3({gm:.17e},{b:.17e},{d:.17e}) {on};")
            }
            Gate::Unitary2 { .. } => {
                return Err(QuantumError::Invalid(format!(
                    "gate {i} (a two-qubit unitary) has no OpenQASM 2.0 form in qelib1.inc"
                )))
            }
        };
    }
    Ok(s)
}

/// The primitives of `g` as statements (gates without a qelib1.inc name).
fn export_lowered(s: &mut String, g: &Gate, params: &[f64], inputs: &[f64]) -> std::fmt::Result {
    let mut prims = Vec::new();
    lower(g, &mut prims);
    for p in prims {
        let t = p.angle().map_or(0.0, |a| a.value(params, inputs));
        match p {
            Gate::Rot { q, .. } => writeln!(s, "{}({t:.17e}) q[{q}];", p.name())?,
            Gate::H(q) => writeln!(s, "h q[{q}];")?,
            Gate::Rzz(a, b, _) => writeln!(s, "rzz({t:.17e}) q[{a}],q[{b}];")?,
            _ => unreachable!("an Ising gate lowers onto rotations, H and RZZ"),
        }
    }
    Ok(())
}
