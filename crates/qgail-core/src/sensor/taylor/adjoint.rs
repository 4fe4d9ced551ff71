//! The exact adjoint of the Taylor kernel: one step backwards through the substeps
//! `T_K(X)^m`, returning the cotangent before the step and `∂F/∂μ_j` of its controls.
//!
//! `d(gᵀ T_K(X) v) = Σ_{a+b≤K−1} β_ab s_bᵀ dX t_a` with `t_a = Xᵃv/a!`, `s_b = (Xᵀ)ᵇg/b!` and
//! `β_ab = a!b!/(a+b+1)!` (derivation in `notes.md`): the derivative of the polynomial actually
//! applied forward, so value and gradient are consistent to rounding.

use super::{StepGen, Taylor, MAX_DEGREE};

/// Buffers of the backward sweep, allocated once per gradient.
#[derive(Debug, Default)]
pub struct Scratch {
    t: Vec<f64>,
    tmp: Vec<f64>,
    states: Vec<Vec<f64>>,
    tt: Vec<f64>,
    ss: Vec<f64>,
    hh: Vec<f64>,
    contracted: Vec<f64>,
}

impl Taylor {
    /// One step backwards: from the state `v` at the step's start and the cotangent `g` of
    /// the state after it, the cotangent before it (`exp(A)ᵀ g`, returned) and `∂F/∂μ_j`
    /// of this step's controls (written to `grad`). `scratch` is reused across steps.
    pub fn step_back(
        &self,
        gen: &StepGen,
        v: &[f64],
        g: &[f64],
        grad: &mut [f64],
        scratch: &mut Scratch,
    ) -> Vec<f64> {
        let (k, m) = (gen.plan.degree, gen.plan.substeps);
        let len = v.len();
        let Scratch {
            t,
            tmp,
            states,
            tt,
            ss,
            hh,
            contracted,
        } = scratch;
        for buf in [&mut *t, &mut *tmp] {
            buf.resize(len, 0.0);
        }
        // Coordinate-major Krylov vectors: tt[i·k + a] = (t_a)_i, ss[i·k + b] = (s_b)_i,
        // hh[i·k + a] = (h_a)_i.
        for buf in [&mut *tt, &mut *ss, &mut *hh] {
            buf.resize(len * k, 0.0);
        }
        contracted.clear();
        contracted.resize(self.grad_entries.len(), 0.0);
        // The substep states, recomputed (memory stays one step's worth).
        states.resize_with(m, Vec::new);
        let mut cur = v.to_vec();
        for state in states.iter_mut() {
            state.clear();
            state.extend_from_slice(&cur);
            self.substep(gen, &mut cur, t, tmp);
        }
        let mut g = g.to_vec();
        for state in states.iter().rev() {
            // t_a = Xᵃ v / a!, a < k.
            t.copy_from_slice(state);
            for a in 0..k {
                if a > 0 {
                    self.apply(&gen.p, 1.0 / (m * a) as f64, t, tmp);
                    std::mem::swap(t, tmp);
                }
                for (i, x) in t.iter().enumerate() {
                    tt[i * k + a] = *x;
                }
            }
            // s_b = (Xᵀ)ᵇ g / b!, b ≤ k; the new cotangent is their sum.
            t.copy_from_slice(&g);
            for b in 0..=k {
                if b > 0 {
                    self.apply_tr(&gen.p_t, 1.0 / (m * b) as f64, t, tmp);
                    std::mem::swap(t, tmp);
                    g.iter_mut().zip(t.iter()).for_each(|(g, t)| *g += t);
                }
                if b < k {
                    for (i, x) in t.iter().enumerate() {
                        ss[i * k + b] = *x;
                    }
                }
            }
            // h_a = Σ_{b ≤ k−1−a} β_ab s_b.
            for (h, s) in hh.chunks_exact_mut(k).zip(ss.chunks_exact(k)) {
                for (a, h) in h.iter_mut().enumerate() {
                    let beta = &self.beta[a * MAX_DEGREE..a * MAX_DEGREE + k - a];
                    *h = beta.iter().zip(s).map(|(w, s)| w * s).sum();
                }
            }
            // (G11 + G22)_rc = Σ_a h_a[r] t_a[c] + h_a[n+r] t_a[n+c], on the control entries.
            let n = self.n;
            let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(a, b)| a * b).sum::<f64>();
            for (acc, &e) in contracted.iter_mut().zip(&self.grad_entries) {
                let (r, c) = (self.pattern.row[e], self.pattern.col[e]);
                *acc += dot(&hh[r * k..(r + 1) * k], &tt[c * k..(c + 1) * k])
                    + dot(
                        &hh[(n + r) * k..(n + r + 1) * k],
                        &tt[(n + c) * k..(n + c + 1) * k],
                    );
            }
        }
        // ∂X/∂μ_j = blockdiag(Δt L_j, Δt L_j) / m.
        for (gj, c) in grad.iter_mut().zip(&self.ctrl) {
            *gj = c.iter().map(|&(u, v)| v * contracted[u]).sum::<f64>() / m as f64;
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{random_controls, sensor};
    use crate::sensor::dynamics::{Dynamics, Kernel};
    use crate::sensor::multi::Probe;
    use crate::sensor::task::ControlTask;
    use crate::sensor::{flatten, Noise};
    use proptest::prelude::*;
    use rand::Rng as _;

    #[test]
    fn agrees_with_the_dense_kernel_state_and_gradient() {
        for (noise, probe) in [
            (Noise::dephasing(), Probe::Product),
            (Noise::emission(), Probe::Ghz),
        ] {
            let s = sensor(noise, 2, probe, 5.0);
            let flat = flatten(&random_controls(&s, 7, 3.0), s.n_controls()).unwrap();
            let at = |kernel| {
                Dynamics::with_kernel(&s.model(), s.probe(), 0.1, kernel)
                    .unwrap()
                    .qfi_and_gradient(&flat)
                    .unwrap()
            };
            let ((f_t, g_t), (f_d, g_d)) = (at(Kernel::Taylor), at(Kernel::Dense));
            assert!((f_t - f_d).abs() < 1e-12 * f_d, "{f_t} vs {f_d}");
            let scale = g_d.iter().fold(1.0f64, |m, g| m.max(g.abs()));
            for (a, b) in g_t.iter().zip(&g_d) {
                assert!((a - b).abs() < 1e-10 * scale, "{a} vs {b}");
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

        /// The adjoint gradient through the Taylor substeps against central differences, on
        /// random two-qubit tasks, controls and components.
        #[test]
        fn gradient_matches_finite_differences(seed in 0u64..1_000_000, emission: bool, ghz: bool) {
            let noise = if emission { Noise::emission() } else { Noise::dephasing() };
            let probe = if ghz { Probe::Ghz } else { Probe::Product };
            let s = sensor(noise, 2, probe, 2.0);
            let dynamics = s.dynamics().unwrap();
            let steps = s.steps().unwrap();
            let flat = flatten(&random_controls(&s, seed, 2.5), s.n_controls()).unwrap();
            let (f, grad) = dynamics.qfi_and_gradient(&flat).unwrap();
            let direct = dynamics.final_state(&flat, steps).unwrap().sld.qfi;
            prop_assert!((f - direct).abs() < 1e-12 * f);
            let gmax = grad.iter().fold(1.0f64, |m, g| m.max(g.abs()));
            let mut rng = crate::rng::rng(seed ^ 0x5eed);
            let h = 1e-5;
            for _ in 0..4 {
                let i = rng.random_range(0..flat.len());
                let (mut up, mut dn) = (flat.clone(), flat.clone());
                up[i] += h;
                dn[i] -= h;
                let fd = (dynamics.final_state(&up, steps).unwrap().sld.qfi
                    - dynamics.final_state(&dn, steps).unwrap().sld.qfi)
                    / (2.0 * h);
                prop_assert!((fd - grad[i]).abs() < 1e-6 * gmax, "component {}: {} vs FD {}", i, grad[i], fd);
            }
        }
    }

    #[test]
    fn three_qubit_gradient_matches_finite_differences() {
        let s = sensor(Noise::dephasing(), 3, Probe::Product, 1.0);
        let dynamics = s.dynamics().unwrap();
        let flat = flatten(&random_controls(&s, 9, 2.0), s.n_controls()).unwrap();
        let (_, grad) = dynamics.qfi_and_gradient(&flat).unwrap();
        let gmax = grad.iter().fold(1.0f64, |m, g| m.max(g.abs()));
        let h = 1e-5;
        // Every control kind of one step: local σ1 σ2 σ3 of each qubit, both couplings.
        for i in (4 * 11..5 * 11).chain([flat.len() - 1]) {
            let (mut up, mut dn) = (flat.clone(), flat.clone());
            up[i] += h;
            dn[i] -= h;
            let fd = (dynamics.final_state(&up, 10).unwrap().sld.qfi
                - dynamics.final_state(&dn, 10).unwrap().sld.qfi)
                / (2.0 * h);
            assert!(
                (fd - grad[i]).abs() < 1e-6 * gmax,
                "component {i}: {} vs FD {fd}",
                grad[i]
            );
        }
    }
}
