//! Plain references for tests of the optimised kernels: the Lindblad equation (eq 25, 30)
//! integrated by classical Runge–Kutta on the complex density matrix and its ω-derivative,
//! written directly from the equations (no real basis, no superoperator, no exponential).

use num_complex::Complex64;

use super::lindblad::{CMat, LindbladModel};

fn c(x: f64) -> Complex64 {
    Complex64::new(x, 0.0)
}

/// The Lindblad right-hand side (eq 25, 30) on a complex matrix, written out:
/// `−i[H, ρ] + Σ_k γ_k (A_k ρ A_k† − ½{A_k†A_k, ρ})`.
pub fn lindblad_rhs(model: &LindbladModel, h: &CMat, rho: &CMat) -> CMat {
    let i = Complex64::new(0.0, 1.0);
    let mut out = (h * rho - rho * h) * (-i);
    for jump in &model.jumps {
        let ad = jump.op.adjoint();
        let ada = &ad * &jump.op;
        out += (&jump.op * rho * &ad - (&ada * rho + rho * &ada) * c(0.5)) * c(jump.rate);
    }
    out
}

/// Plain reference: classical fourth-order Runge–Kutta with `sub` substeps per control
/// step on the complex pair `(ρ, ∂ωρ)`, `d∂ωρ/dt = L(∂ωρ) − i[∂ωH, ρ]`. No real basis,
/// no superoperator, no exponential.
pub fn rk4(
    model: &LindbladModel,
    rho0: &CMat,
    controls: &[Vec<f64>],
    dt: f64,
    sub: usize,
) -> (CMat, CMat) {
    let i = Complex64::new(0.0, 1.0);
    let (mut rho, mut drho) = (rho0.clone(), CMat::zeros(rho0.nrows(), rho0.ncols()));
    let h_step = dt / sub as f64;
    for mu in controls {
        let mut h = model.h0.clone();
        for (hj, &u) in model.controls.iter().zip(mu) {
            h += hj * c(u);
        }
        let f = |r: &CMat, dr: &CMat| {
            let dh = (&model.dh0 * r - r * &model.dh0) * (-i);
            (lindblad_rhs(model, &h, r), lindblad_rhs(model, &h, dr) + dh)
        };
        for _ in 0..sub {
            let (k1, l1) = f(&rho, &drho);
            let (k2, l2) = f(
                &(&rho + &k1 * c(h_step / 2.0)),
                &(&drho + &l1 * c(h_step / 2.0)),
            );
            let (k3, l3) = f(
                &(&rho + &k2 * c(h_step / 2.0)),
                &(&drho + &l2 * c(h_step / 2.0)),
            );
            let (k4, l4) = f(&(&rho + &k3 * c(h_step)), &(&drho + &l3 * c(h_step)));
            rho += (k1 + k2 * c(2.0) + k3 * c(2.0) + k4) * c(h_step / 6.0);
            drho += (l1 + l2 * c(2.0) + l3 * c(2.0) + l4) * c(h_step / 6.0);
        }
    }
    (rho, drho)
}
