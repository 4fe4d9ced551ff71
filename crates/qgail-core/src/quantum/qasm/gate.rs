//! One gate statement of the OpenQASM 2.0 subset: `NAME[(ANGLES)] q[i][,q[j]]`, with
//! qelib1.inc's meaning of each name. Up to a global phase (which no expectation sees):
//! `u1(λ) = p(λ) = diag(1, e^{iλ})`; `u3(θ, φ, λ) = RZ(φ)·RY(θ)·RZ(λ)`, which is
//! PennyLane's `Rot(λ, θ, φ)`; `u2(φ, λ) = u3(π/2, φ, λ)`. `crx`, `cry`, `crz` are the
//! controlled rotations, `rxx`, `ryy`, `rzz` the two-qubit Pauli rotations exp(−iθ P⊗P/2).

use super::expr::{expr_list, matching_paren};
use super::parse::operand;
use crate::quantum::gates::{Angle, Axis, Fixed1, Gate};

/// The names read, for the error message.
const NAMES: &str = "rx ry rz p u1 u2 u3 h x y z s sdg t tdg cz cx rzz rxx ryy crx cry crz";

/// One gate statement.
pub(super) fn gate(name: &str, rest: &str, reg: &str, n: usize) -> Result<Gate, String> {
    let (n_angles, arity) = match name {
        "rx" | "ry" | "rz" | "p" | "u1" => (1, 1),
        "u2" => (2, 1),
        "u3" => (3, 1),
        "h" | "x" | "y" | "z" | "s" | "sdg" | "t" | "tdg" => (0, 1),
        "cz" | "cx" => (0, 2),
        "rzz" | "rxx" | "ryy" | "crx" | "cry" | "crz" => (1, 2),
        _ => return Err(format!("gate `{name}` is not in qgail's subset ({NAMES})")),
    };
    let (angles, args) = match rest.strip_prefix('(') {
        Some(inner) => {
            let close = matching_paren(inner).ok_or("unbalanced parentheses")?;
            (expr_list(&inner[..close])?, &inner[close + 1..])
        }
        None => (Vec::new(), rest),
    };
    let qs = args
        .split(',')
        .map(|a| operand(a, reg, n))
        .collect::<Result<Vec<_>, _>>()?;
    if angles.len() != n_angles {
        return Err(match n_angles {
            0 => format!("`{name}` takes no angle"),
            1 if angles.is_empty() => format!("`{name}` needs an angle"),
            k => format!("`{name}` takes {k} angles, got {}", angles.len()),
        });
    }
    if qs.len() != arity {
        return Err(format!(
            "`{name}` acts on {arity} qubit(s), got {}",
            qs.len()
        ));
    }
    if arity == 2 && qs[0] == qs[1] {
        return Err(format!("`{name}` acts twice on qubit {}", qs[0]));
    }
    let a = |k: usize| Angle::Const(angles[k]);
    let q = qs[0];
    let rot = |axis| Gate::Rot {
        axis,
        q,
        angle: a(0),
    };
    let fixed = |f| Gate::Fixed(f, q);
    let ctl = |axis| Gate::Controlled {
        axis,
        c: qs[0],
        t: qs[1],
        angle: a(0),
    };
    let ising = |axis| Gate::Ising {
        axis,
        a: qs[0],
        b: qs[1],
        angle: a(0),
    };
    Ok(match name {
        "rx" => rot(Axis::X),
        "ry" => rot(Axis::Y),
        "rz" => rot(Axis::Z),
        "p" | "u1" => Gate::Phase(q, a(0)),
        "u2" => Gate::Euler {
            q,
            angles: [a(1), Angle::Const(std::f64::consts::FRAC_PI_2), a(0)],
        },
        "u3" => Gate::Euler {
            q,
            angles: [a(2), a(0), a(1)],
        },
        "h" => Gate::H(q),
        "x" => Gate::X(q),
        "y" => fixed(Fixed1::Y),
        "z" => fixed(Fixed1::Z),
        "s" => fixed(Fixed1::S),
        "sdg" => fixed(Fixed1::Sdg),
        "t" => fixed(Fixed1::T),
        "tdg" => fixed(Fixed1::Tdg),
        "cz" => Gate::Cz(qs[0], qs[1]),
        "cx" => Gate::Cnot(qs[0], qs[1]),
        "rxx" => ising(Axis::X),
        "ryy" => ising(Axis::Y),
        "crx" => ctl(Axis::X),
        "cry" => ctl(Axis::Y),
        "crz" => ctl(Axis::Z),
        _ => Gate::Rzz(qs[0], qs[1], a(0)),
    })
}

#[cfg(test)]
mod tests {
    use crate::quantum::qasm::parse;
    use proptest::prelude::*;

    proptest! {
        /// Any bytes give a program or an error, never a panic.
        #[test]
        fn arbitrary_text_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
            let _ = parse(&String::from_utf8_lossy(&bytes));
        }

        /// Gate statements built from the subset's pieces parse or fail cleanly.
        #[test]
        fn gate_like_statements_never_panic(
            name in "(rx|u3|u2|p|crx|ryy|sdg|cx|u1|t)",
            args in "[-+*/(),.0-9pi ]{0,20}",
            qs in "(q\\[[0-3]\\](,q\\[[0-3]\\]){0,2})?",
        ) {
            let text = format!("OPENQASM 2.0;\nqreg q[3];\n{name}({args}) {qs};\n{name} {qs};\n");
            let _ = parse(&text);
        }
    }
}
