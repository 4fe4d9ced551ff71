//! Lowering: every named gate onto the primitives the simulators run (RX/RY/RZ, H, X,
//! CZ, CNOT, RZZ and the two-qubit unitary). Each identity is exact up to one global phase
//! of the whole circuit, which changes no expectation, probability or sample, and keeps
//! each angle's gradient exact (the chain rule of a coefficient lives in
//! [`Angle::value`]/[`Angle::accumulate`]).
//!
//! - `Rot(φ, θ, ω) = RZ(ω)·RY(θ)·RZ(φ)`: three rotations, RZ(φ) first.
//! - `P(φ) = diag(1, e^{iφ}) = e^{iφ/2}·RZ(φ)`; likewise `Z = i·RZ(π)`,
//!   `S = e^{iπ/4}·RZ(π/2)`, `T = e^{iπ/8}·RZ(π/4)` (and the adjoints with −), `Y = i·RY(π)`.
//! - A constant single-qubit unitary: its Z-Y-Z Euler angles ([`super::unitary::zyz`]).
//! - `CRZ(θ) = RZ_t(θ/2)·RZZ_ct(−θ/2)`, exactly (no phase): on control 0 the factors are
//!   `RZ_t(θ/2)·RZ_t(−θ/2) = I`, on control 1 (`Z_c = −1`) `RZ_t(θ/2)·RZ_t(θ/2) = RZ_t(θ)`.
//!   Both factors are diagonal, so a CRZ joins the compiler's merged diagonals.
//! - `CRX(θ) = H_t·CRZ(θ)·H_t` since `H·Z·H = X`, and `CRY(θ) = V_t·CRZ(θ)·V_t†` with
//!   `V = RZ(π/2)·H` since `V·Z·V† = RZ(π/2)·X·RZ(−π/2) = Y`. The basis change cancels on
//!   control 0 (`V·V† = I`), so these are exact too, phase included.
//! - `IsingXX(θ) = (H⊗H)·RZZ(θ)·(H⊗H)`, `IsingYY(θ) = (V⊗V)·RZZ(θ)·(V†⊗V†)`.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

use super::gates::{Angle, Axis, Fixed1, Gate};
use super::unitary::zyz;

fn rot(axis: Axis, q: usize, angle: Angle) -> Gate {
    Gate::Rot { axis, q, angle }
}

fn rz(q: usize, v: f64) -> Gate {
    rot(Axis::Z, q, Angle::Const(v))
}

/// `V† = H·RZ(−π/2)` in time order (RZ first), the basis change `Y → Z` of `IsingYY` and
/// `CRY` (module docs).
fn y_to_z(q: usize, out: &mut Vec<Gate>) {
    out.extend([rz(q, -FRAC_PI_2), Gate::H(q)]);
}

/// `V = RZ(π/2)·H` in time order (H first), the basis change `Z → Y`.
fn z_to_y(q: usize, out: &mut Vec<Gate>) {
    out.extend([Gate::H(q), rz(q, FRAC_PI_2)]);
}

/// Append the primitives of `g`, in time order, to `out` (a primitive is itself).
pub fn lower(g: &Gate, out: &mut Vec<Gate>) {
    match *g {
        Gate::Euler {
            q,
            angles: [phi, theta, omega],
        } => out.extend([
            rot(Axis::Z, q, phi),
            rot(Axis::Y, q, theta),
            rot(Axis::Z, q, omega),
        ]),
        Gate::Phase(q, angle) => out.push(rot(Axis::Z, q, angle)),
        Gate::Fixed(f, q) => out.push(match f {
            Fixed1::Y => rot(Axis::Y, q, Angle::Const(PI)),
            Fixed1::Z => rz(q, PI),
            Fixed1::S => rz(q, FRAC_PI_2),
            Fixed1::Sdg => rz(q, -FRAC_PI_2),
            Fixed1::T => rz(q, FRAC_PI_4),
            Fixed1::Tdg => rz(q, -FRAC_PI_4),
        }),
        Gate::Unitary1 { q, m } => {
            let (b, g, d) = zyz(&m);
            out.extend([rz(q, d), rot(Axis::Y, q, Angle::Const(g)), rz(q, b)]);
        }
        Gate::Controlled { axis, c, t, angle } => {
            match axis {
                Axis::X => out.push(Gate::H(t)),
                Axis::Y => y_to_z(t, out),
                Axis::Z => {}
            }
            out.extend([
                rot(Axis::Z, t, angle.times(0.5)),
                Gate::Rzz(c, t, angle.times(-0.5)),
            ]);
            match axis {
                Axis::X => out.push(Gate::H(t)),
                Axis::Y => z_to_y(t, out),
                Axis::Z => {}
            }
        }
        Gate::Ising { axis, a, b, angle } => {
            match axis {
                Axis::X => out.extend([Gate::H(a), Gate::H(b)]),
                Axis::Y => {
                    y_to_z(a, out);
                    y_to_z(b, out);
                }
                Axis::Z => {}
            }
            out.push(Gate::Rzz(a, b, angle));
            match axis {
                Axis::X => out.extend([Gate::H(a), Gate::H(b)]),
                Axis::Y => {
                    z_to_y(a, out);
                    z_to_y(b, out);
                }
                Axis::Z => {}
            }
        }
        Gate::Rot { .. }
        | Gate::H(_)
        | Gate::X(_)
        | Gate::Cz(..)
        | Gate::Cnot(..)
        | Gate::Rzz(..)
        | Gate::Unitary2 { .. } => out.push(*g),
    }
}

/// The primitives of a gate list, in time order.
pub fn lower_all(gates: &[Gate]) -> Vec<Gate> {
    let mut out = Vec::with_capacity(gates.len());
    for g in gates {
        lower(g, &mut out);
    }
    out
}
