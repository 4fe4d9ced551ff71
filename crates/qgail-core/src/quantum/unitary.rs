//! Constant unitaries: the unitarity check of a user's matrix, the two-qubit matrix on a
//! state vector, and the Z-Y-Z Euler angles of a single-qubit unitary.
//!
//! **Euler angles.** Every U ∈ U(2) is `e^{iα}·RZ(β)·RY(γ)·RZ(δ)`. With
//! `RZ(β)RY(γ)RZ(δ) = [[e^{−i(β+δ)/2} cos γ/2, −e^{−i(β−δ)/2} sin γ/2],
//! [e^{i(β−δ)/2} sin γ/2, e^{i(β+δ)/2} cos γ/2]]`, divide U by a square root of its
//! determinant to get `V = [[a, −b̄], [b, ā]]` ∈ SU(2); then `γ = 2·atan2(|b|, |a|)`,
//! `arg a = −(β+δ)/2` and `arg b = (β−δ)/2`, so `β = arg b − arg a` and `δ = −arg a − arg b`
//! (either argument is 0 where its entry vanishes: only the other combination matters
//! there). The global phase `e^{iα}` changes no expectation, probability or sample.

use num_complex::Complex64 as C64;

use super::gates::{M2, M4};

/// Tolerance of the unitarity check: the largest entry of `U†U − I`.
pub const UNITARY_TOL: f64 = 1e-10;

/// The largest entry of `|U†U − I|` for the `d×d` row-major matrix `m` (d = 2 or 4).
pub fn unitarity_error(m: &[C64], d: usize) -> f64 {
    let mut worst: f64 = 0.0;
    for i in 0..d {
        for j in 0..d {
            let mut s = C64::new(if i == j { -1.0 } else { 0.0 }, 0.0);
            for k in 0..d {
                s += m[k * d + i].conj() * m[k * d + j];
            }
            worst = worst.max(s.norm());
        }
    }
    worst
}

/// `m†`.
pub fn dagger4(m: &M4) -> M4 {
    std::array::from_fn(|i| m[(i % 4) * 4 + i / 4].conj())
}

/// `conj(m)` (the column side of a density matrix, `noise::density`).
pub fn conj4(m: &M4) -> M4 {
    m.map(|v| v.conj())
}

/// Apply `m` (indexed by `2·bit_a + bit_b`, [`super::Gate::Unitary2`]) to qubits `a`, `b`
/// of `psi` in place.
pub fn apply_2q(psi: &mut [C64], a: usize, b: usize, m: &M4) {
    let (ma, mb) = (1usize << a, 1usize << b);
    for x in 0..psi.len() {
        if x & (ma | mb) != 0 {
            continue;
        }
        let idx = [x, x | mb, x | ma, x | ma | mb];
        let v = idx.map(|i| psi[i]);
        for (r, &i) in idx.iter().enumerate() {
            psi[i] =
                m[4 * r] * v[0] + m[4 * r + 1] * v[1] + m[4 * r + 2] * v[2] + m[4 * r + 3] * v[3];
        }
    }
}

/// Z-Y-Z Euler angles `(β, γ, δ)` of a unitary `u`: `u = e^{iα}·RZ(β)·RY(γ)·RZ(δ)` (module
/// docs). `u` must be unitary (checked by the caller).
pub fn zyz(u: &M2) -> (f64, f64, f64) {
    let det = u[0] * u[3] - u[1] * u[2];
    let r = det.sqrt();
    let (a, b) = (u[0] / r, u[2] / r);
    let gamma = 2.0 * b.norm().atan2(a.norm());
    let (pa, pb) = (arg(a), arg(b));
    (pb - pa, gamma, -pa - pb)
}

/// The argument of `z`, 0 for an entry that vanishes to rounding.
fn arg(z: C64) -> f64 {
    if z.norm() < 1e-300 {
        0.0
    } else {
        z.im.atan2(z.re)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantum::gates::{mul, rot, Axis, Fixed1};

    fn rz(t: f64) -> M2 {
        rot(Axis::Z, (t / 2.0).cos(), (t / 2.0).sin())
    }
    fn ry(t: f64) -> M2 {
        rot(Axis::Y, (t / 2.0).cos(), (t / 2.0).sin())
    }

    /// `a = e^{iα} b` for one α.
    fn equal_up_to_phase(a: &[C64], b: &[C64]) -> bool {
        let k = (0..a.len())
            .max_by(|&i, &j| b[i].norm().total_cmp(&b[j].norm()))
            .unwrap();
        let ph = a[k] / b[k];
        (ph.norm() - 1.0).abs() < 1e-12 && a.iter().zip(b).all(|(x, y)| (x - ph * y).norm() < 1e-12)
    }

    #[test]
    fn euler_angles_rebuild_the_matrix() {
        let mut cases: Vec<M2> = Fixed1::ALL.iter().map(|f| f.matrix()).collect();
        cases.push(crate::quantum::gates::hadamard());
        cases.push(crate::quantum::gates::pauli_x());
        use rand::Rng as _;
        let mut r = crate::rng::rng(5);
        for _ in 0..50 {
            let (a, b, c, d) = (
                r.random_range(-4.0..4.0),
                r.random_range(-4.0..4.0),
                r.random_range(-4.0..4.0),
                r.random_range(-4.0..4.0),
            );
            let m = mul(&rz(a), &mul(&ry(b), &rz(c)));
            cases.push(m.map(|v| v * C64::from_polar(1.0, d)));
        }
        for u in cases {
            assert!(unitarity_error(&u, 2) < 1e-14);
            let (b, g, d) = zyz(&u);
            let v = mul(&rz(b), &mul(&ry(g), &rz(d)));
            assert!(equal_up_to_phase(&v, &u), "{u:?} vs {v:?}");
        }
    }

    #[test]
    fn a_two_qubit_matrix_reads_qubit_a_as_the_high_bit() {
        // CNOT with control a, target b: |a b⟩ = |1 0⟩ ↦ |1 1⟩.
        let (o, z) = (C64::new(1.0, 0.0), C64::new(0.0, 0.0));
        let mut m = [z; 16];
        for (r, c) in [(0, 0), (1, 1), (2, 3), (3, 2)] {
            m[4 * r + c] = o;
        }
        assert!(unitarity_error(&m, 4) == 0.0);
        let mut psi = vec![z; 8];
        psi[1 << 2] = o; // qubit 2 set
        apply_2q(&mut psi, 2, 0, &m);
        assert_eq!(psi[(1 << 2) | 1], o);
        apply_2q(&mut psi, 2, 0, &dagger4(&m));
        assert_eq!(psi[1 << 2], o);
        m[0] = C64::new(1.0 + 1e-9, 0.0);
        assert!(unitarity_error(&m, 4) > UNITARY_TOL);
    }
}
