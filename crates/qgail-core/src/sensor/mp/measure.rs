//! Classical Fisher information of a fixed measurement, beside the QFI matrix.
//!
//! A measurement with effects `E_k` (`Σ E_k = I`) gives outcome probabilities
//! `p_k = tr(E_k ρ)` and `∂_i p_k = tr(E_k ∂_iρ)`, and the classical Fisher information matrix
//! `C_ij = Σ_k ∂_ip_k ∂_jp_k / p_k` (outcomes with `p_k ≤` [`PROB_TOL`] are left out: their
//! derivative vanishes with them for a physical state). `C ≤ F` for every measurement
//! (Braunstein–Caves), with equality for the SLD eigenbasis in the one-parameter case.
//! With two parameters and a two-outcome measurement (one qubit in one basis) `C` has rank
//! one: such a measurement cannot estimate both, and its `Tr(W C⁻¹)` is infinite.

use nalgebra::DMatrix;
use num_complex::Complex64;

use super::super::lindblad::{trace_prod, CMat};
use super::super::multi::embed;
use super::super::presets::pauli;

/// Outcome probabilities at or below this are left out of the classical Fisher information.
pub const PROB_TOL: f64 = 1e-14;

/// A fixed measurement on every qubit of the sensor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Measurement {
    /// Projective, each qubit in the σ1 eigenbasis `|±⟩` (2ⁿ outcomes).
    X,
    /// Projective, each qubit in the σ2 eigenbasis `|±i⟩`.
    Y,
    /// Projective, each qubit in the computational (σ3) basis.
    Z,
    /// The three product bases above with probability 1/3 each (3·2ⁿ outcomes).
    Pauli,
}

impl Measurement {
    /// Every measurement, in order.
    pub const ALL: [Measurement; 4] = [
        Measurement::X,
        Measurement::Y,
        Measurement::Z,
        Measurement::Pauli,
    ];

    /// `x`, `y`, `z` or `pauli`.
    pub fn name(&self) -> &'static str {
        match self {
            Measurement::X => "x",
            Measurement::Y => "y",
            Measurement::Z => "z",
            Measurement::Pauli => "pauli",
        }
    }

    /// The effects on `n` qubits (qubit 0 leftmost, as [`embed`]).
    pub fn effects(&self, n: usize) -> Vec<CMat> {
        match self {
            Measurement::X => basis_effects(0, n),
            Measurement::Y => basis_effects(1, n),
            Measurement::Z => basis_effects(2, n),
            Measurement::Pauli => (0..3)
                .flat_map(|a| basis_effects(a, n))
                .map(|e| e * Complex64::from(1.0 / 3.0))
                .collect(),
        }
    }
}

/// Projectors `Π_{s_0} ⊗ … ⊗ Π_{s_{n−1}}` with `Π_± = (I ± σ_a)/2`.
fn basis_effects(axis: usize, n: usize) -> Vec<CMat> {
    let paulis = pauli();
    let s = &paulis[axis];
    let id = CMat::identity(2, 2);
    let half = Complex64::from(0.5);
    let one = [(&id + s) * half, (&id - s) * half];
    let d = 1 << n;
    (0..d)
        .map(|bits| {
            let mut e = CMat::identity(d, d);
            for q in 0..n {
                e = &e * embed(&one[(bits >> (n - 1 - q)) & 1], q, n);
            }
            e
        })
        .collect()
}

/// Classical Fisher information matrix of `effects` on `(ρ, [∂_iρ])`.
pub fn classical_fisher(rho: &CMat, drhos: &[CMat], effects: &[CMat]) -> DMatrix<f64> {
    let m = drhos.len();
    let mut c = DMatrix::zeros(m, m);
    for e in effects {
        let p = trace_prod(e, rho).re;
        if p <= PROB_TOL {
            continue;
        }
        let dp: Vec<f64> = drhos.iter().map(|d| trace_prod(e, d).re).collect();
        for i in 0..m {
            for j in 0..m {
                c[(i, j)] += dp[i] * dp[j] / p;
            }
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor::mp::fisher::qfi_matrix;

    #[test]
    fn effects_resolve_the_identity_and_cfi_is_below_qfi() {
        for n in 1..=2 {
            for m in Measurement::ALL {
                let sum = m
                    .effects(n)
                    .iter()
                    .fold(CMat::zeros(1 << n, 1 << n), |a, e| a + e);
                assert!((sum - CMat::identity(1 << n, 1 << n))
                    .iter()
                    .all(|z| z.norm() < 1e-14));
            }
        }
        // A qubit with Bloch vector (a cos φ, a sin φ, 0): ∂ω along φ, ∂η radial.
        let c = |re: f64| Complex64::new(re, 0.0);
        let [s1, s2, _] = pauli();
        let (a, phi, t) = (0.6f64, 0.4f64, 5.0);
        let rho = (CMat::identity(2, 2) + &s1 * c(a * phi.cos()) + &s2 * c(a * phi.sin())) * c(0.5);
        let d_omega = (&s1 * c(-a * t * phi.sin()) + &s2 * c(a * t * phi.cos())) * c(0.5);
        let d_eta = (&s1 * c(-t * a * phi.cos()) + &s2 * c(-t * a * phi.sin())) * c(0.5);
        let ds = [d_omega, d_eta];
        let f = qfi_matrix(&rho, &ds).f;
        for m in Measurement::ALL {
            let cfi = classical_fisher(&rho, &ds, &m.effects(1));
            let gap = &f - &cfi;
            // F − C is positive semi-definite.
            assert!(gap[(0, 0)] > -1e-10 && gap.determinant() > -1e-8, "{m:?}");
        }
        // One basis, two outcomes: rank one.
        assert!(
            classical_fisher(&rho, &ds, &Measurement::X.effects(1))
                .determinant()
                .abs()
                < 1e-10
        );
        // σ1 probabilities p± = (1 ± a cos φ)/2: C_ωω = (a t sin φ)² / (1 − a² cos² φ).
        let cx = classical_fisher(&rho, &ds, &Measurement::X.effects(1));
        let want = (a * t * phi.sin()).powi(2) / (1.0 - (a * phi.cos()).powi(2));
        assert!((cx[(0, 0)] - want).abs() < 1e-12);
    }
}
