//! The SLD quantum Fisher information matrix and the weighted bound `Tr(W F⁻¹)`.
//!
//! **Definition.** For parameters θ_1…θ_m the SLDs solve `∂_iρ = (L_iρ + ρL_i)/2` (eq 28 for
//! each parameter) and `F_ij = Re tr(ρ {L_i, L_j})/2 = Re tr(∂_iρ L_j)`. With
//! `ρ = Σ_k λ_k |k⟩⟨k|` and `D_i = U†∂_iρ U`, `(L_i)_kl = 2 (D_i)_kl / (λ_k + λ_l)`, so
//! `F_ij = Σ_kl 2 Re[(D_i)_kl conj((D_j)_kl)] / (λ_k + λ_l)`. Pairs with
//! `λ_k + λ_l ≤` [`crate::sensor::qfi::SUPPORT_TOL`] are left out (0/0 on a state of lower rank), exactly as the
//! single-parameter [`crate::sensor::qfi::sld`] does, so `F_11` is that function's QFI.
//! The multi-parameter Cramér–Rao bound is `Cov(θ̂) ≥ F⁻¹/M`, and for weights `W` the scalar
//! `Tr(W Cov) ≥ Tr(W F⁻¹)/M`. It is attainable when `Im tr(ρ L_i L_j) = 0` (the SLDs commute
//! on the state); otherwise it is a lower bound only (the Holevo bound lies between it and
//! twice it).
//!
//! **Derivatives** (GRAPE's gradient). With `K_ρ(X) = (ρX + Xρ)/2` (self-adjoint for the
//! Hilbert–Schmidt product `⟨A, B⟩ = Re tr(A B)` on Hermitian matrices), `L_i = K_ρ⁻¹(∂_iρ)`
//! and `F_ij = ⟨∂_iρ, K_ρ⁻¹ ∂_jρ⟩`. Then
//! `dF_ij = ⟨d∂_iρ, L_j⟩ + ⟨L_i, d∂_jρ⟩ − ⟨L_i, K_dρ(L_j)⟩` and
//! `⟨L_i, K_dρ(L_j)⟩ = Re tr(dρ {L_i, L_j})/2`. For `J = Tr(W F⁻¹)`,
//! `dJ = −Tr(W F⁻¹ dF F⁻¹) = −Σ_ij M_ij dF_ij` with `M = F⁻¹ W F⁻¹` (symmetric for symmetric
//! W), hence
//! - `∂J/∂(∂_kρ) = −2 Σ_j M_kj L_j`,
//! - `∂J/∂ρ = Σ_ij M_ij (L_i L_j + L_j L_i)/2`.
//!
//! For one parameter (`M = W/F²`) these are `−(2W/F²) L` and `(W/F²) L²`, i.e. `−W/F²`
//! times the single-parameter `2L` and `−L²` of `../notes.md`. The tests check `F` against
//! the single-parameter QFI along every direction (`vᵀFv` is the QFI of `Σ v_i ∂_iρ`) and the
//! derivatives against central differences.

use nalgebra::{DMatrix, SymmetricEigen};
use num_complex::Complex64;

use super::super::lindblad::CMat;
use super::super::qfi::{eigenbasis, support_pairs};
use super::super::SensorError;

/// A QFI matrix below this ratio of smallest to largest eigenvalue is singular: some
/// combination of the parameters is not estimable from the state.
pub const SINGULAR_TOL: f64 = 1e-12;

/// The SLD QFI matrix with the SLDs.
#[derive(Clone, Debug)]
pub struct FisherMatrix {
    /// `F_ij = Re tr(ρ {L_i, L_j})/2` (symmetric, positive semi-definite).
    pub f: DMatrix<f64>,
    /// The SLD `L_i` of each parameter (Hermitian), in the computational basis.
    pub slds: Vec<CMat>,
}

/// QFI matrix and SLDs of `(ρ, [∂_1ρ, …, ∂_mρ])`; all Hermitian d×d.
pub fn qfi_matrix(rho: &CMat, drhos: &[CMat]) -> FisherMatrix {
    let d = rho.nrows();
    let m = drhos.len();
    let eig = eigenbasis(rho);
    let u = &eig.eigenvectors;
    let ds: Vec<CMat> = drhos.iter().map(|dr| u.adjoint() * dr * u).collect();
    let mut ls = vec![CMat::zeros(d, d); m];
    let mut f = DMatrix::zeros(m, m);
    for (k, l, s) in support_pairs(&eig.eigenvalues) {
        for i in 0..m {
            ls[i][(k, l)] = ds[i][(k, l)] * (2.0 / s);
            for j in 0..m {
                f[(i, j)] += 2.0 * (ds[i][(k, l)] * ds[j][(k, l)].conj()).re / s;
            }
        }
    }
    FisherMatrix {
        f,
        slds: ls.iter().map(|l| u * l * u.adjoint()).collect(),
    }
}

/// `F⁻¹` of a symmetric positive-definite QFI matrix, or the error naming the singular
/// matrix (`what`, e.g. `QFI matrix`) when its eigenvalue ratio is below [`SINGULAR_TOL`].
pub fn inverse(f: &DMatrix<f64>, what: &str) -> Result<DMatrix<f64>, SensorError> {
    let sym = (f + f.transpose()) * 0.5;
    let eig = SymmetricEigen::new(sym);
    let max = eig.eigenvalues.max();
    let min = eig.eigenvalues.min();
    if !(max.is_finite() && min.is_finite() && max > 0.0 && min > SINGULAR_TOL * max) {
        return Err(SensorError::Singular {
            matrix: what.to_string(),
            min,
            max,
        });
    }
    let inv_diag = DMatrix::from_diagonal(&eig.eigenvalues.map(|v| 1.0 / v));
    Ok(&eig.eigenvectors * inv_diag * eig.eigenvectors.transpose())
}

/// `Tr(W F⁻¹)` with `W = diag(w)`; errors if `F` is singular (the bound is infinite).
pub fn weighted_bound(f: &DMatrix<f64>, w: &[f64], what: &str) -> Result<f64, SensorError> {
    let inv = inverse(f, what)?;
    Ok((0..w.len()).map(|i| w[i] * inv[(i, i)]).sum())
}

/// `J = Tr(W F⁻¹)` and its derivatives `(∂J/∂ρ, [∂J/∂(∂_kρ)])` as Hermitian matrices
/// (gradient for the product `Re tr(G dX)`; derivation at the top of this file).
pub fn bound_and_cotangents(
    fm: &FisherMatrix,
    w: &[f64],
) -> Result<(f64, CMat, Vec<CMat>), SensorError> {
    let inv = inverse(&fm.f, "QFI matrix")?;
    let m = w.len();
    let bound = (0..m).map(|i| w[i] * inv[(i, i)]).sum();
    let wm = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(w));
    let mm = &inv * wm * &inv;
    let mm = (&mm + mm.transpose()) * 0.5;
    let d = fm.slds[0].nrows();
    let mut g_rho = CMat::zeros(d, d);
    let mut g_d = vec![CMat::zeros(d, d); m];
    for i in 0..m {
        for j in 0..m {
            let c = Complex64::from(mm[(i, j)]);
            g_d[i] -= &fm.slds[j] * (c * 2.0);
            let prod = &fm.slds[i] * &fm.slds[j];
            g_rho += (&prod + prod.adjoint()) * (c * 0.5);
        }
    }
    Ok((bound, g_rho, g_d))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor::qfi::qfi;

    fn c(re: f64, im: f64) -> Complex64 {
        Complex64::new(re, im)
    }

    fn bloch(r: [f64; 3], id: f64) -> CMat {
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

    /// A random-looking full-rank 3×3 state and two derivative directions.
    fn qutrit() -> (CMat, Vec<CMat>) {
        let a = CMat::from_fn(3, 3, |i, j| {
            c(0.3 * i as f64 - 0.2 * j as f64, 0.1 * (i * j) as f64 + 0.05)
        });
        let rho = &a * a.adjoint() + CMat::identity(3, 3) * c(0.2, 0.0);
        let rho = &rho / rho.trace();
        let h1 = CMat::from_fn(3, 3, |i, j| {
            c((i + 2 * j) as f64 * 0.1, (i as f64 - j as f64) * 0.2)
        });
        let h1 = &h1 + h1.adjoint();
        let h2 = CMat::from_fn(3, 3, |i, j| c(((i * j) as f64).cos(), 0.0)) - CMat::identity(3, 3);
        let h2 = (&h2 + h2.adjoint()) * c(0.5, 0.0);
        let i = c(0.0, 1.0);
        let d1 = (&h1 * &rho - &rho * &h1) * (-i);
        let d2 = &h2 - &rho * h2.trace(); // traceless, not a commutator
        let d2 = (&d2 + d2.adjoint()) * c(0.05, 0.0);
        (rho, vec![d1, d2])
    }

    #[test]
    fn directions_reproduce_the_single_parameter_qfi() {
        let (rho, ds) = qutrit();
        let fm = qfi_matrix(&rho, &ds);
        assert!((fm.f[(0, 1)] - fm.f[(1, 0)]).abs() < 1e-12);
        for v in [[1.0, 0.0], [0.0, 1.0], [0.6, -0.8], [1.3, 0.4]] {
            let dv = &ds[0] * c(v[0], 0.0) + &ds[1] * c(v[1], 0.0);
            let vfv: f64 = (0..2)
                .flat_map(|i| (0..2).map(move |j| (i, j)))
                .map(|(i, j)| v[i] * fm.f[(i, j)] * v[j])
                .sum();
            assert!((vfv - qfi(&rho, &dv)).abs() < 1e-11 * vfv.max(1.0), "{v:?}");
        }
        // The SLD equation and F_ij = Re tr(ρ {L_i, L_j})/2.
        for (l, d) in fm.slds.iter().zip(&ds) {
            let lhs = (&rho * l + l * &rho) * c(0.5, 0.0);
            assert!((lhs - d).iter().all(|z| z.norm() < 1e-12));
        }
        let anti = &fm.slds[0] * &fm.slds[1] + &fm.slds[1] * &fm.slds[0];
        assert!(((&rho * anti).trace().re / 2.0 - fm.f[(0, 1)]).abs() < 1e-12);
    }

    #[test]
    fn qubit_omega_eta_is_diagonal_with_the_bloch_values() {
        // |r| = e^{-ηt} in the xy plane: ∂ω rotates (tangent), ∂η shortens (radial).
        let (t, eta) = (5.0f64, 0.1f64);
        let a = (-eta * t).exp();
        let r = [a, 0.0, 0.0];
        let d_omega = [0.0, t * a, 0.0];
        let d_eta = [-t * a, 0.0, 0.0];
        let fm = qfi_matrix(&bloch(r, 1.0), &[bloch(d_omega, 0.0), bloch(d_eta, 0.0)]);
        assert!((fm.f[(0, 0)] - t * t * a * a).abs() < 1e-10);
        let want = t * t * a * a / (1.0 - a * a);
        assert!((fm.f[(1, 1)] - want).abs() < 1e-10 * want);
        assert!(fm.f[(0, 1)].abs() < 1e-12);
        let j = weighted_bound(&fm.f, &[1.0, 1.0], "QFI matrix").unwrap();
        assert!((j - (1.0 / fm.f[(0, 0)] + 1.0 / fm.f[(1, 1)])).abs() < 1e-12);
    }

    #[test]
    fn singular_matrix_is_an_error_naming_it() {
        let (rho, ds) = qutrit();
        let fm = qfi_matrix(&rho, &[ds[0].clone(), &ds[0] * c(2.0, 0.0)]);
        let e = weighted_bound(&fm.f, &[1.0, 1.0], "QFI matrix").unwrap_err();
        assert!(e.to_string().contains("QFI matrix"), "{e}");
        assert!(bound_and_cotangents(&fm, &[1.0, 1.0]).is_err());
    }

    #[test]
    fn cotangents_match_central_differences() {
        let (rho, ds) = qutrit();
        let w = [1.0, 2.5];
        let j_of = |r: &CMat, d: &[CMat]| bound_and_cotangents(&qfi_matrix(r, d), &w).unwrap().0;
        let (_, g_rho, g_d) = bound_and_cotangents(&qfi_matrix(&rho, &ds), &w).unwrap();
        // Hermitian directions E: dJ = Re tr(G E).
        let e = CMat::from_fn(3, 3, |i, j| {
            c(0.1 * (i + j) as f64 - 0.2, 0.07 * (i as f64 - j as f64))
        });
        let e = (&e + e.adjoint()) * c(0.5, 0.0);
        let h = 1e-6;
        let fd =
            (j_of(&(&rho + &e * c(h, 0.0)), &ds) - j_of(&(&rho - &e * c(h, 0.0)), &ds)) / (2.0 * h);
        let an = (&g_rho * &e).trace().re;
        assert!(
            (fd - an).abs() < 1e-6 * an.abs().max(1.0),
            "ρ: {fd} vs {an}"
        );
        for k in 0..2 {
            let shift = |s: f64| {
                let mut d = ds.clone();
                d[k] += &e * c(s, 0.0);
                d
            };
            let fd = (j_of(&rho, &shift(h)) - j_of(&rho, &shift(-h))) / (2.0 * h);
            let an = (&g_d[k] * &e).trace().re;
            assert!(
                (fd - an).abs() < 1e-6 * an.abs().max(1.0),
                "∂_{k}ρ: {fd} vs {an}"
            );
        }
    }
}
