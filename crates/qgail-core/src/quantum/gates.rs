//! Gates, angles and 2×2 matrix helpers.
//!
//! Every rotation is `R_P(θ) = exp(−iθP/2)` for a Pauli `P`; `RZZ(θ) = exp(−iθ Z⊗Z/2)`.
//! An angle is a constant, a trainable parameter, or an encoded input `θ = λ·s_i` (eq 4)
//! whose scale `λ` is fixed or trainable; a parameter or a trainable scale may carry a
//! fixed coefficient (the half angles of the controlled rotations, [`super::lower`]).
//!
//! The gates RX/RY/RZ, H, X, CZ, CNOT, RZZ and the two-qubit unitary are the *primitives*
//! the simulators run; every other gate (PennyLane's `Rot`, `PhaseShift`, Y, Z, S, T, the
//! controlled rotations, `IsingXX`/`IsingYY`, a one-qubit unitary) keeps its name in the
//! circuit and is lowered onto primitives when the circuit is built ([`super::lower`]).

use num_complex::Complex64 as C64;

/// A 2×2 complex matrix, row-major `[m00, m01, m10, m11]`.
pub type M2 = [C64; 4];

/// Identity.
pub const I2: M2 = [
    C64::new(1.0, 0.0),
    C64::new(0.0, 0.0),
    C64::new(0.0, 0.0),
    C64::new(1.0, 0.0),
];

/// Rotation axis of a single-qubit rotation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    X = 0,
    Y = 1,
    Z = 2,
}

/// Scale `λ` of an encoded angle `θ = λ·s_i`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scale {
    /// A fixed (frozen) scale.
    Fixed(f64),
    /// Trainable: `params[index]`.
    Param(usize),
    /// Trainable with a fixed coefficient: `coef · params[param]`.
    ParamTimes { param: usize, coef: f64 },
}

/// The angle of a rotation gate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Angle {
    /// A constant angle (not differentiated).
    Const(f64),
    /// A trainable parameter `params[index]`.
    Param(usize),
    /// An encoded input: `θ = scale · inputs[input]` (eq 4).
    Input { input: usize, scale: Scale },
    /// A trainable parameter with a fixed coefficient: `θ = coef · params[param]`.
    ParamTimes { param: usize, coef: f64 },
}

impl Angle {
    /// The angle's value for `params` and one sample's `inputs`.
    #[inline]
    pub fn value(&self, params: &[f64], inputs: &[f64]) -> f64 {
        match *self {
            Angle::Const(v) => v,
            Angle::Param(p) => params[p],
            Angle::Input { input, scale } => scale.value(params) * inputs[input],
            Angle::ParamTimes { param, coef } => coef * params[param],
        }
    }

    /// The angle `k·θ`, with the same parameters and inputs (exact for every variant:
    /// the coefficient multiplies a constant, a fixed scale or a parameter's coefficient).
    pub fn times(&self, k: f64) -> Angle {
        match *self {
            Angle::Const(v) => Angle::Const(k * v),
            Angle::Param(param) => Angle::ParamTimes { param, coef: k },
            Angle::ParamTimes { param, coef } => Angle::ParamTimes {
                param,
                coef: k * coef,
            },
            Angle::Input { input, scale } => Angle::Input {
                input,
                scale: match scale {
                    Scale::Fixed(v) => Scale::Fixed(k * v),
                    Scale::Param(param) => Scale::ParamTimes { param, coef: k },
                    Scale::ParamTimes { param, coef } => Scale::ParamTimes {
                        param,
                        coef: k * coef,
                    },
                },
            },
        }
    }

    /// True when the angle is the same for every sample of a batch.
    pub fn is_batch_constant(&self) -> bool {
        !matches!(self, Angle::Input { .. })
    }

    /// Add `g = ∂f/∂θ` into the parameter and input gradients by the chain rule.
    #[inline]
    pub fn accumulate(
        &self,
        g: f64,
        params: &[f64],
        inputs: &[f64],
        dparams: &mut [f64],
        dinputs: &mut [f64],
    ) {
        match *self {
            Angle::Const(_) => {}
            Angle::Param(p) => dparams[p] += g,
            // θ = c·p: ∂θ/∂p = c.
            Angle::ParamTimes { param, coef } => dparams[param] += g * coef,
            // θ = λ·s: ∂θ/∂s = λ, and ∂θ/∂p = s (λ = p) or c·s (λ = c·p).
            Angle::Input { input, scale } => {
                dinputs[input] += g * scale.value(params);
                match scale {
                    Scale::Param(p) => dparams[p] += g * inputs[input],
                    Scale::ParamTimes { param, coef } => dparams[param] += g * coef * inputs[input],
                    Scale::Fixed(_) => {}
                }
            }
        }
    }
}

impl Scale {
    #[inline]
    pub fn value(&self, params: &[f64]) -> f64 {
        match *self {
            Scale::Fixed(v) => v,
            Scale::Param(p) => params[p],
            Scale::ParamTimes { param, coef } => coef * params[param],
        }
    }
}

/// One gate of a circuit. Qubit 0 is the least significant bit of a basis-state index.
// The two-qubit unitary's 256-byte matrix is stored inline so that a gate stays `Copy`
// (circuits hold hundreds of gates at most, and every simulator copies gates freely).
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Gate {
    /// `R_axis(θ)` on qubit `q`.
    Rot { axis: Axis, q: usize, angle: Angle },
    /// Hadamard.
    H(usize),
    /// Pauli X (NOT).
    X(usize),
    /// Controlled-Z (symmetric).
    Cz(usize, usize),
    /// CNOT with `(control, target)`.
    Cnot(usize, usize),
    /// `RZZ(θ) = exp(−iθ Z_a Z_b / 2)`.
    Rzz(usize, usize, Angle),
    /// A constant two-qubit unitary on `(a, b)`: `m[4r + c]`, rows and columns indexed by
    /// `2·bit_a + bit_b` (qubit `a` the more significant, as PennyLane's `QubitUnitary` on
    /// wires `[a, b]`). Stored inline so that a gate stays `Copy`.
    Unitary2 { a: usize, b: usize, m: M4 },
    /// PennyLane's `Rot(φ, θ, ω) = RZ(ω)·RY(θ)·RZ(φ)` (RZ(φ) first), `angles = [φ, θ, ω]`.
    Euler { q: usize, angles: [Angle; 3] },
    /// Phase shift `P(φ) = diag(1, e^{iφ})`.
    Phase(usize, Angle),
    /// A constant single-qubit gate (Pauli Y or Z, S, T or their adjoints).
    Fixed(Fixed1, usize),
    /// Controlled `R_axis(θ)` with `(control, target)`.
    Controlled {
        axis: Axis,
        c: usize,
        t: usize,
        angle: Angle,
    },
    /// `exp(−iθ P_a P_b / 2)` for `P = X` (PennyLane's `IsingXX`) or `Y` (`IsingYY`);
    /// `IsingZZ` is [`Gate::Rzz`].
    Ising {
        axis: Axis,
        a: usize,
        b: usize,
        angle: Angle,
    },
    /// A constant single-qubit unitary.
    Unitary1 { q: usize, m: M2 },
}

/// The constant single-qubit gates besides H and X.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fixed1 {
    Y,
    Z,
    S,
    Sdg,
    T,
    Tdg,
}

impl Fixed1 {
    /// Every constant gate, for parsers and tests.
    pub const ALL: [Fixed1; 6] = [
        Fixed1::Y,
        Fixed1::Z,
        Fixed1::S,
        Fixed1::Sdg,
        Fixed1::T,
        Fixed1::Tdg,
    ];

    /// Lower-case OpenQASM / spec name.
    pub fn name(self) -> &'static str {
        match self {
            Fixed1::Y => "y",
            Fixed1::Z => "z",
            Fixed1::S => "s",
            Fixed1::Sdg => "sdg",
            Fixed1::T => "t",
            Fixed1::Tdg => "tdg",
        }
    }

    /// The textbook matrix: Y = [[0, −i], [i, 0]], Z = diag(1, −1), S = diag(1, i),
    /// T = diag(1, e^{iπ/4}), and the adjoints.
    pub fn matrix(self) -> M2 {
        let (z, o) = (C64::new(0.0, 0.0), C64::new(1.0, 0.0));
        let ph = |a: f64| [o, z, z, C64::from_polar(1.0, a)];
        use std::f64::consts::FRAC_PI_4;
        match self {
            Fixed1::Y => [z, C64::new(0.0, -1.0), C64::new(0.0, 1.0), z],
            Fixed1::Z => [o, z, z, -o],
            Fixed1::S => ph(2.0 * FRAC_PI_4),
            Fixed1::Sdg => ph(-2.0 * FRAC_PI_4),
            Fixed1::T => ph(FRAC_PI_4),
            Fixed1::Tdg => ph(-FRAC_PI_4),
        }
    }
}

/// A 4×4 complex matrix, row-major.
pub type M4 = [C64; 16];

impl Gate {
    /// Qubits the gate acts on.
    pub fn qubits(&self) -> Vec<usize> {
        match *self {
            Gate::Rot { q, .. }
            | Gate::H(q)
            | Gate::X(q)
            | Gate::Euler { q, .. }
            | Gate::Phase(q, _)
            | Gate::Fixed(_, q)
            | Gate::Unitary1 { q, .. } => vec![q],
            Gate::Cz(a, b)
            | Gate::Cnot(a, b)
            | Gate::Rzz(a, b, _)
            | Gate::Unitary2 { a, b, .. }
            | Gate::Controlled { c: a, t: b, .. }
            | Gate::Ising { a, b, .. } => vec![a, b],
        }
    }

    /// The angle of a gate with exactly one (the primitives' rule: every primitive with an
    /// angle is `exp(−iθP/2)` for a Pauli string `P`).
    pub fn angle(&self) -> Option<Angle> {
        match *self {
            Gate::Rot { angle, .. }
            | Gate::Rzz(_, _, angle)
            | Gate::Phase(_, angle)
            | Gate::Controlled { angle, .. }
            | Gate::Ising { angle, .. } => Some(angle),
            _ => None,
        }
    }

    /// Every angle of the gate, in its parameter order.
    pub fn angles(&self) -> Vec<Angle> {
        match *self {
            Gate::Euler { angles, .. } => angles.to_vec(),
            _ => self.angle().into_iter().collect(),
        }
    }

    /// True for the gates the simulators run directly (the rest are lowered,
    /// [`super::lower`]).
    pub fn is_primitive(&self) -> bool {
        matches!(
            self,
            Gate::Rot { .. }
                | Gate::H(_)
                | Gate::X(_)
                | Gate::Cz(..)
                | Gate::Cnot(..)
                | Gate::Rzz(..)
                | Gate::Unitary2 { .. }
        )
    }

    /// Lower-case OpenQASM / spec name.
    pub fn name(&self) -> &'static str {
        match self {
            Gate::Rot { axis: Axis::X, .. } => "rx",
            Gate::Rot { axis: Axis::Y, .. } => "ry",
            Gate::Rot { axis: Axis::Z, .. } => "rz",
            Gate::H(_) => "h",
            Gate::X(_) => "x",
            Gate::Cz(..) => "cz",
            Gate::Cnot(..) => "cx",
            Gate::Rzz(..) => "rzz",
            Gate::Unitary2 { .. } | Gate::Unitary1 { .. } => "unitary",
            Gate::Euler { .. } => "rot",
            Gate::Phase(..) => "p",
            Gate::Fixed(f, _) => f.name(),
            Gate::Controlled { axis: Axis::X, .. } => "crx",
            Gate::Controlled { axis: Axis::Y, .. } => "cry",
            Gate::Controlled { axis: Axis::Z, .. } => "crz",
            Gate::Ising { axis: Axis::X, .. } => "rxx",
            Gate::Ising { axis: Axis::Y, .. } => "ryy",
            Gate::Ising { axis: Axis::Z, .. } => "rzz",
        }
    }
}

/// `R_axis(θ)` from `(cos θ/2, sin θ/2)`.
#[inline]
pub fn rot(axis: Axis, c: f64, s: f64) -> M2 {
    let z = C64::new(0.0, 0.0);
    match axis {
        Axis::X => [
            C64::new(c, 0.0),
            C64::new(0.0, -s),
            C64::new(0.0, -s),
            C64::new(c, 0.0),
        ],
        Axis::Y => [
            C64::new(c, 0.0),
            C64::new(-s, 0.0),
            C64::new(s, 0.0),
            C64::new(c, 0.0),
        ],
        Axis::Z => [C64::new(c, -s), z, z, C64::new(c, s)],
    }
}

/// Hadamard matrix.
pub fn hadamard() -> M2 {
    let h = std::f64::consts::FRAC_1_SQRT_2;
    [
        C64::new(h, 0.0),
        C64::new(h, 0.0),
        C64::new(h, 0.0),
        C64::new(-h, 0.0),
    ]
}

/// Pauli X matrix.
pub fn pauli_x() -> M2 {
    let (o, z) = (C64::new(1.0, 0.0), C64::new(0.0, 0.0));
    [z, o, o, z]
}

/// Matrix product `a·b`.
#[inline]
pub fn mul(a: &M2, b: &M2) -> M2 {
    [
        a[0] * b[0] + a[1] * b[2],
        a[0] * b[1] + a[1] * b[3],
        a[2] * b[0] + a[3] * b[2],
        a[2] * b[1] + a[3] * b[3],
    ]
}

/// Conjugate transpose.
#[inline]
pub fn dagger(a: &M2) -> M2 {
    [a[0].conj(), a[2].conj(), a[1].conj(), a[3].conj()]
}

/// Apply the 2×2 matrix `m` to qubit `q` of the state vector `psi` in place.
#[inline]
pub fn apply_1q(psi: &mut [C64], q: usize, m: &M2) {
    let stride = 1usize << q;
    let dim = psi.len();
    let mut base = 0;
    while base < dim {
        for i0 in base..base + stride {
            let i1 = i0 + stride;
            let (a, b) = (psi[i0], psi[i1]);
            psi[i0] = m[0] * a + m[1] * b;
            psi[i1] = m[2] * a + m[3] * b;
        }
        base += 2 * stride;
    }
}

/// Rotate the Bloch-type vector `t` (components X, Y, Z) for moving the adjoint frame
/// back across a rotation by `θ` about `axis` (`c = cos θ`, `s = sin θ`): `t_Q ← Im⟨λ|G Q G†|ψ⟩`.
/// See `adjoint.md`.
#[inline]
pub fn frame_rot(t: &mut [f64; 3], axis: Axis, c: f64, s: f64) {
    let (i, j) = match axis {
        Axis::Z => (0, 1),
        Axis::X => (1, 2),
        Axis::Y => (2, 0),
    };
    let (a, b) = (t[i], t[j]);
    t[i] = c * a + s * b;
    t[j] = c * b - s * a;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &M2, b: &M2) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).norm() < 1e-14)
    }

    #[test]
    fn rotations_are_unitary_and_compose() {
        for axis in [Axis::X, Axis::Y, Axis::Z] {
            let (a, b) = (0.7f64, -1.9f64);
            let ra = rot(axis, (a / 2.0).cos(), (a / 2.0).sin());
            let rb = rot(axis, (b / 2.0).cos(), (b / 2.0).sin());
            let rab = rot(axis, ((a + b) / 2.0).cos(), ((a + b) / 2.0).sin());
            assert!(close(&mul(&ra, &rb), &rab));
            assert!(close(&mul(&ra, &dagger(&ra)), &I2));
        }
        assert!(close(&mul(&hadamard(), &hadamard()), &I2));
    }
}
