//! The textbook simulator: every gate of a circuit *as built* (not lowered onto
//! primitives, [`crate::quantum::lower`]) applied as its dense matrix, written from its
//! definition (PennyLane's, for the gates named after PennyLane's). It is the oracle that
//! the lowering and the fast kernels are checked against.
//!
//! A two-qubit matrix is indexed by `2·bit_a + bit_b` for the gate's qubits `(a, b)` in
//! the order [`Gate::qubits`] lists them (control first).

use num_complex::Complex64 as C64;

use crate::quantum::circuit::Circuit;
use crate::quantum::gates::{apply_1q, Axis, Gate};
use crate::quantum::unitary::apply_2q;

fn c(re: f64, im: f64) -> C64 {
    C64::new(re, im)
}

/// `R_axis(θ) = cos(θ/2)·I − i sin(θ/2)·P`.
fn rotation(axis: Axis, t: f64) -> [C64; 4] {
    let (co, si) = ((t / 2.0).cos(), (t / 2.0).sin());
    match axis {
        Axis::X => [c(co, 0.0), c(0.0, -si), c(0.0, -si), c(co, 0.0)],
        Axis::Y => [c(co, 0.0), c(-si, 0.0), c(si, 0.0), c(co, 0.0)],
        Axis::Z => [c(co, -si), c(0.0, 0.0), c(0.0, 0.0), c(co, si)],
    }
}

/// `exp(−iθ P⊗P/2) = cos(θ/2)·I − i sin(θ/2)·P⊗P` with
/// X⊗X = antidiag(1, 1, 1, 1), Y⊗Y = antidiag(−1, 1, 1, −1), Z⊗Z = diag(1, −1, −1, 1).
fn ising(axis: Axis, t: f64) -> Vec<C64> {
    let (co, si) = ((t / 2.0).cos(), (t / 2.0).sin());
    let mut m = vec![c(0.0, 0.0); 16];
    for k in 0..4 {
        m[5 * k] = c(co, 0.0);
    }
    let pp: [(usize, usize, f64); 4] = match axis {
        Axis::X => [(0, 3, 1.0), (1, 2, 1.0), (2, 1, 1.0), (3, 0, 1.0)],
        Axis::Y => [(0, 3, -1.0), (1, 2, 1.0), (2, 1, 1.0), (3, 0, -1.0)],
        Axis::Z => [(0, 0, 1.0), (1, 1, -1.0), (2, 2, -1.0), (3, 3, 1.0)],
    };
    for (r, col, v) in pp {
        m[4 * r + col] += c(0.0, -si * v);
    }
    m
}

/// The dense matrix of one gate for `params` and one sample's `inputs`: 2×2 or 4×4,
/// row-major.
pub fn matrix(g: &Gate, params: &[f64], inputs: &[f64]) -> Vec<C64> {
    let v = |a: &crate::quantum::Angle| a.value(params, inputs);
    let r = std::f64::consts::FRAC_1_SQRT_2;
    let z = c(0.0, 0.0);
    let one = c(1.0, 0.0);
    let diag4 = |d: [C64; 4]| {
        let mut m = vec![z; 16];
        for (k, v) in d.into_iter().enumerate() {
            m[5 * k] = v;
        }
        m
    };
    match g {
        Gate::Rot { axis, angle, .. } => rotation(*axis, v(angle)).to_vec(),
        Gate::H(_) => vec![c(r, 0.0), c(r, 0.0), c(r, 0.0), c(-r, 0.0)],
        Gate::X(_) => vec![z, one, one, z],
        Gate::Fixed(f, _) => f.matrix().to_vec(),
        Gate::Phase(_, a) => vec![one, z, z, C64::from_polar(1.0, v(a))],
        Gate::Euler { angles, .. } => {
            // Rot(φ, θ, ω) = [[e^{−i(φ+ω)/2} cos θ/2, −e^{i(φ−ω)/2} sin θ/2],
            //                 [e^{−i(φ−ω)/2} sin θ/2,  e^{i(φ+ω)/2} cos θ/2]].
            let (p, t, o) = (v(&angles[0]), v(&angles[1]), v(&angles[2]));
            let (co, si) = ((t / 2.0).cos(), (t / 2.0).sin());
            vec![
                C64::from_polar(co, -(p + o) / 2.0),
                -C64::from_polar(si, (p - o) / 2.0),
                C64::from_polar(si, -(p - o) / 2.0),
                C64::from_polar(co, (p + o) / 2.0),
            ]
        }
        Gate::Unitary1 { m, .. } => m.to_vec(),
        Gate::Cz(..) => diag4([one, one, one, -one]),
        Gate::Cnot(..) => {
            let mut m = vec![z; 16];
            for (row, col) in [(0, 0), (1, 1), (2, 3), (3, 2)] {
                m[4 * row + col] = one;
            }
            m
        }
        Gate::Rzz(_, _, a) => ising(Axis::Z, v(a)),
        Gate::Ising { axis, angle, .. } => ising(*axis, v(angle)),
        Gate::Controlled { axis, angle, .. } => {
            // |0⟩⟨0| ⊗ I + |1⟩⟨1| ⊗ R_axis(θ).
            let mut m = diag4([one, one, z, z]);
            let u = rotation(*axis, v(angle));
            for (k, e) in u.iter().enumerate() {
                m[4 * (2 + k / 2) + 2 + k % 2] = *e;
            }
            m
        }
        Gate::Unitary2 { m, .. } => m.to_vec(),
    }
}

/// The final state of one sample, gate by gate from |0…0⟩.
pub fn simulate(circuit: &Circuit, params: &[f64], inputs: &[f64]) -> Vec<C64> {
    let mut psi = vec![C64::new(0.0, 0.0); 1 << circuit.num_qubits()];
    psi[0] = C64::new(1.0, 0.0);
    for g in circuit.gates() {
        let m = matrix(g, params, inputs);
        match g.qubits()[..] {
            [q] => apply_1q(&mut psi, q, &[m[0], m[1], m[2], m[3]]),
            [a, b] => apply_2q(&mut psi, a, b, &std::array::from_fn(|k| m[k])),
            _ => unreachable!("a gate acts on one or two qubits"),
        }
    }
    psi
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantum::unitary::unitarity_error;
    use crate::quantum::{Angle, Fixed1};

    /// Every textbook matrix is unitary, and a controlled rotation is the identity on
    /// control 0.
    #[test]
    fn matrices_are_unitary() {
        let a = Angle::Const(0.83);
        let mut gates = vec![
            Gate::Phase(0, a),
            Gate::Euler {
                q: 0,
                angles: [a, Angle::Const(-1.4), Angle::Const(2.2)],
            },
        ];
        gates.extend(Fixed1::ALL.map(|f| Gate::Fixed(f, 0)));
        for axis in [Axis::X, Axis::Y, Axis::Z] {
            gates.push(Gate::Controlled {
                axis,
                c: 0,
                t: 1,
                angle: a,
            });
            gates.push(Gate::Ising {
                axis,
                a: 0,
                b: 1,
                angle: a,
            });
        }
        for g in &gates {
            let m = matrix(g, &[], &[]);
            let d = if m.len() == 4 { 2 } else { 4 };
            assert!(unitarity_error(&m, d) < 1e-15, "{g:?}");
            if let Gate::Controlled { .. } = g {
                assert_eq!(
                    (m[0], m[5], m[1], m[4]),
                    (c(1.0, 0.0), c(1.0, 0.0), c(0.0, 0.0), c(0.0, 0.0))
                );
            }
        }
    }
}
