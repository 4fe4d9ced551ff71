//! Quantum Fisher information from the symmetric logarithmic derivative (eq 27–28) and
//! the quantum Cramér–Rao bound (eq 29).
//!
//! With `ρ = Σ_i λ_i |i⟩⟨i|`, the SLD is `L_ij = 2⟨i|∂ρ|j⟩ / (λ_i + λ_j)` on the pairs with
//! `λ_i + λ_j > 0` and `F = tr(∂ρ L) = Σ 2|⟨i|∂ρ|j⟩|² / (λ_i + λ_j)`. Pairs whose
//! eigenvalue sum is below [`SUPPORT_TOL`] are treated as outside the support (their
//! contribution is 0/0 for a state of lower rank). The gradients used by GRAPE are
//! `∂F/∂(∂ρ) = 2L` and `∂F/∂ρ = −L²` (derivation in `notes.md`).

use nalgebra::{DVector, Dyn, SymmetricEigen};
use num_complex::Complex64;

use super::lindblad::CMat;

/// Eigenvalue sums `λ_i + λ_j` at or below this are outside the support of ρ.
pub const SUPPORT_TOL: f64 = 1e-12;

/// QFI and the symmetric logarithmic derivative.
#[derive(Clone, Debug)]
pub struct Sld {
    /// `F = tr(ρ L²) = tr(∂ρ L)`.
    pub qfi: f64,
    /// The SLD `L` (Hermitian), in the computational basis.
    pub sld: CMat,
}

/// The eigen-decomposition `ρ = U diag(λ) U†` of `rho`, hermitised against rounding first.
pub fn eigenbasis(rho: &CMat) -> SymmetricEigen<Complex64, Dyn> {
    SymmetricEigen::new((rho + rho.adjoint()) * Complex64::from(0.5))
}

/// The index pairs `(i, j)` of the eigenbasis with `λ_i + λ_j` above [`SUPPORT_TOL`], each
/// with that sum, row by row: the terms of the SLD and of the QFI (matrix).
pub fn support_pairs(lambda: &DVector<f64>) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
    let d = lambda.len();
    (0..d)
        .flat_map(move |i| (0..d).map(move |j| (i, j, lambda[i] + lambda[j])))
        .filter(|&(_, _, s)| s > SUPPORT_TOL)
}

/// QFI and SLD of `(ρ, ∂ωρ)`; both must be Hermitian d×d.
pub fn sld(rho: &CMat, drho: &CMat) -> Sld {
    let d = rho.nrows();
    let eig = eigenbasis(rho);
    let u = &eig.eigenvectors;
    let dr = u.adjoint() * drho * u;
    let mut l = CMat::zeros(d, d);
    let mut qfi = 0.0;
    for (i, j, s) in support_pairs(&eig.eigenvalues) {
        l[(i, j)] = dr[(i, j)] * (2.0 / s);
        qfi += 2.0 * dr[(i, j)].norm_sqr() / s;
    }
    Sld {
        qfi,
        sld: u * l * u.adjoint(),
    }
}

/// QFI of `(ρ, ∂ωρ)` (eq 27–28).
pub fn qfi(rho: &CMat, drho: &CMat) -> f64 {
    sld(rho, drho).qfi
}

/// Quantum Cramér–Rao bound (eq 29): the smallest standard deviation `1/√(M F)` of an
/// unbiased estimator of ω from `m` repetitions.
pub fn qcrb(qfi: f64, m: u64) -> f64 {
    1.0 / (m as f64 * qfi).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(re: f64, im: f64) -> Complex64 {
        Complex64::new(re, im)
    }

    /// Bloch-vector formula for a qubit: F = |∂r|² + (r·∂r)²/(1 − |r|²).
    fn bloch_qfi(r: [f64; 3], dr: [f64; 3]) -> f64 {
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        dot(dr, dr) + dot(r, dr).powi(2) / (1.0 - dot(r, r))
    }

    fn from_bloch(r: [f64; 3], id: f64) -> CMat {
        CMat::from_row_slice(
            2,
            2,
            &[
                c(id + r[2], 0.0),
                c(r[0], -r[1]),
                c(r[0], r[1]),
                c(id - r[2], 0.0),
            ],
        ) * c(0.5, 0.0)
    }

    #[test]
    fn qubit_matches_bloch_formula_and_sld_equation() {
        let r = [0.3, -0.4, 0.5];
        let dr = [0.7, 0.2, -0.1];
        let rho = from_bloch(r, 1.0);
        let drho = from_bloch(dr, 0.0);
        let s = sld(&rho, &drho);
        assert!((s.qfi - bloch_qfi(r, dr)).abs() < 1e-12);
        // eq 28: ∂ρ = (ρL + Lρ)/2, and eq 27: F = tr(ρ L²).
        let lhs = (&rho * &s.sld + &s.sld * &rho) * c(0.5, 0.0);
        assert!((lhs - &drho).iter().all(|z| z.norm() < 1e-12));
        let f27 = (&rho * &s.sld * &s.sld).trace().re;
        assert!((f27 - s.qfi).abs() < 1e-12);
        assert!((qcrb(4.0, 100) - 0.05).abs() < 1e-15);
    }

    #[test]
    fn pure_state_excludes_the_kernel() {
        // |+⟩ rotating about z: F = 4 Var(σz/2)·t² → with ∂ρ = -i t [σz/2, ρ], F = t².
        let t = 3.0;
        let rho = from_bloch([1.0, 0.0, 0.0], 1.0);
        let drho = from_bloch([0.0, t, 0.0], 0.0);
        assert!((qfi(&rho, &drho) - t * t).abs() < 1e-10);
    }
}
