//! Exact propagation of `(∂ωx, x)` for larger systems (n ≥ 2 qubits): the action of each
//! step's exponential on the state vector, by Taylor substeps over sparse superoperators,
//! and the exact adjoint gradient of the QFI through it.
//!
//! A step applies `exp(A)`, `A = Δt [[L, ∂ωL], [0, L]]` (eq 31 with the ω-derivative,
//! `notes.md`), as `T_K(X)^m` with `X = A/m` and `T_K` the degree-K Taylor polynomial. The
//! degree and the substep count are chosen per step so that `‖X‖₁ ≤ θ_K`, where
//! `Σ_{k>K} θ_K^k/k! ≤ 1.2e-16`: the same truncation level as the dense kernels
//! ([`super::expm`], [`super::block`]), so this is the exponential to double precision, not
//! an approximation of the dynamics. Each substep is K sparse matrix–vector products; no
//! 2·4ⁿ × 2·4ⁿ matrix is ever formed (the dense kernels multiply 64×64 blocks for three
//! qubits, 256×256 for four).
//!
//! Gradient: the derivative of the polynomial actually applied,
//! `d(gᵀ T_K(X) v) = Σ_{a+b≤K−1} a!b!/(a+b+1)! · s_bᵀ dX t_a` with `t_a = Xᵃv/a!` and
//! `s_b = (Xᵀ)ᵇg/b!` (derivation in `notes.md`), so the gradient is exact for the computed
//! map (L-BFGS sees a consistent function and gradient).
//!
//! - this file: the plan (degree, substeps), the sparse products, the forward step;
//! - `adjoint.rs`: the backward step and its gradient contraction;
//! - `sparse.rs`: the compressed-row patterns.
//!
//! Tests compare it with a plain Runge–Kutta on the complex `(ρ, ∂ωρ)`
//! (`sensor/reference.rs`) and with the dense kernel.

use nalgebra::{DMatrix, DVector};

mod adjoint;
mod sparse;

pub use adjoint::Scratch;
use sparse::Csr;

/// Truncation level of the Taylor remainder (as in [`super::expm`]).
const TOL: f64 = 1.2e-16;
/// Taylor degrees considered per step.
const MIN_DEGREE: usize = 6;
pub(crate) const MAX_DEGREE: usize = 24;

/// `Σ_{k>K} θ^k/k!` (θ ≥ 0).
fn remainder(theta: f64, k: usize) -> f64 {
    let mut term = (1..=k + 1).fold(1.0, |t, j| t * theta / j as f64);
    let mut sum = 0.0f64;
    for j in k + 2..k + 400 {
        sum += term;
        term *= theta / j as f64;
        if term <= 1e-20 * sum {
            break;
        }
    }
    sum
}

/// Largest `θ` with `remainder(θ, k) ≤ TOL` (bisection).
fn theta(k: usize) -> f64 {
    let (mut lo, mut hi) = (0.0, 16.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if remainder(mid, k) <= TOL {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Degree and substeps of one step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Plan {
    pub degree: usize,
    pub substeps: usize,
}

/// The step generators of a controlled model as sparse real matrices.
#[derive(Clone, Debug)]
pub struct Taylor {
    n: usize,
    /// Pattern of `L0` and every `L_j`; `p0 = Δt L0` on it.
    pattern: Csr,
    p0: Vec<f64>,
    /// `Δt L_j` as (index into `grad_entries`, value) pairs.
    ctrl: Vec<Vec<(usize, f64)>>,
    /// Pattern indices where some control is nonzero (where the gradient is contracted).
    grad_entries: Vec<usize>,
    /// The transposed pattern and where its entries are in `pattern`.
    pattern_t: Csr,
    perm_t: Vec<usize>,
    /// `Δt ∂ωL` on its own pattern, transposed too, and its column sums of |·|.
    q: Csr,
    q_val: Vec<f64>,
    q_t: Csr,
    q_t_val: Vec<f64>,
    q_colsum: Vec<f64>,
    x0: Vec<f64>,
    thetas: Vec<f64>,
    /// `β_ab = a! b! / (a+b+1)!`, row-major `MAX_DEGREE × MAX_DEGREE`.
    beta: Vec<f64>,
}

/// One step's `Δt L` on the pattern (and on the transposed pattern), with its plan.
#[derive(Clone, Debug)]
pub struct StepGen {
    p: Vec<f64>,
    p_t: Vec<f64>,
    pub plan: Plan,
}

impl Taylor {
    /// From the real superoperators (`n × n`) and the initial coordinates.
    pub fn new(
        l0: &DMatrix<f64>,
        dl: &DMatrix<f64>,
        l_ctrl: &[DMatrix<f64>],
        x0: &DVector<f64>,
        dt: f64,
    ) -> Self {
        let n = l0.nrows();
        let mut mats = vec![l0];
        mats.extend(l_ctrl.iter());
        let pattern = Csr::union(n, &mats);
        let p0 = pattern.values(l0).iter().map(|v| v * dt).collect();
        let ctrl_mats: Vec<&DMatrix<f64>> = l_ctrl.iter().collect();
        let grad_entries: Vec<usize> = (0..pattern.col.len())
            .filter(|&e| {
                let (i, j) = (pattern.row[e], pattern.col[e]);
                ctrl_mats.iter().any(|m| m[(i, j)] != 0.0)
            })
            .collect();
        let ctrl = l_ctrl
            .iter()
            .map(|m| {
                grad_entries
                    .iter()
                    .enumerate()
                    .filter_map(|(u, &e)| {
                        let v = m[(pattern.row[e], pattern.col[e])];
                        (v != 0.0).then_some((u, v * dt))
                    })
                    .collect()
            })
            .collect();
        let q = Csr::union(n, &[dl]);
        let q_val: Vec<f64> = q.values(dl).iter().map(|v| v * dt).collect();
        let (q_t, q_perm) = q.transpose();
        let q_t_val = q_perm.iter().map(|&e| q_val[e]).collect();
        let (pattern_t, perm_t) = pattern.transpose();
        let mut q_colsum = vec![0.0; n];
        for (&j, v) in q.col.iter().zip(&q_val) {
            q_colsum[j] += v.abs();
        }
        let mut beta = vec![0.0; MAX_DEGREE * MAX_DEGREE];
        for a in 0..MAX_DEGREE {
            for b in 0..MAX_DEGREE - a {
                // a! b! / (a+b+1)! = 1 / ((a+b+1) · C(a+b, a)).
                let binom = (1..=b).fold(1.0, |c, i| c * (a + i) as f64 / i as f64);
                beta[a * MAX_DEGREE + b] = 1.0 / ((a + b + 1) as f64 * binom);
            }
        }
        Self {
            n,
            pattern,
            p0,
            ctrl,
            grad_entries,
            pattern_t,
            perm_t,
            q,
            q_val,
            q_t,
            q_t_val,
            q_colsum,
            x0: x0.iter().copied().collect(),
            thetas: (0..=MAX_DEGREE).map(theta).collect(),
            beta,
        }
    }

    /// Initial augmented vector `(0, x0)`.
    pub fn initial(&self) -> Vec<f64> {
        let mut v = vec![0.0; 2 * self.n];
        v[self.n..].copy_from_slice(&self.x0);
        v
    }

    /// `Δt L(μ)` and the plan minimising the matrix–vector products (`degree × substeps`).
    pub fn generator(&self, mu: &[f64]) -> StepGen {
        let mut p = self.p0.clone();
        let mut entries = vec![0.0; self.grad_entries.len()];
        for (c, &u) in self.ctrl.iter().zip(mu) {
            if u != 0.0 {
                for &(k, v) in c {
                    entries[k] += u * v;
                }
            }
        }
        for (&e, v) in self.grad_entries.iter().zip(&entries) {
            p[e] += v;
        }
        let mut colsum = self.q_colsum.clone();
        for (&j, v) in self.pattern.col.iter().zip(&p) {
            colsum[j] += v.abs();
        }
        let norm = colsum.iter().fold(0.0, |m: f64, &c| m.max(c));
        let plan = (MIN_DEGREE..=MAX_DEGREE)
            .map(|degree| Plan {
                degree,
                substeps: ((norm / self.thetas[degree]).ceil() as usize).max(1),
            })
            .min_by_key(|p| p.degree * p.substeps)
            .expect("a degree");
        let p_t = self.perm_t.iter().map(|&e| p[e]).collect();
        StepGen { p, p_t, plan }
    }

    /// `y = s X x` for the block generator with `Δt L` values `p`.
    fn apply(&self, p: &[f64], s: f64, x: &[f64], y: &mut [f64]) {
        let n = self.n;
        let (xt, xb) = x.split_at(n);
        let (yt, yb) = y.split_at_mut(n);
        for i in 0..n {
            let (a, b) = (self.pattern.start[i], self.pattern.start[i + 1]);
            let (mut top, mut bot) = (0.0, 0.0);
            for (&j, &v) in self.pattern.col[a..b].iter().zip(&p[a..b]) {
                top += v * xt[j];
                bot += v * xb[j];
            }
            let (a, b) = (self.q.start[i], self.q.start[i + 1]);
            for (&j, &v) in self.q.col[a..b].iter().zip(&self.q_val[a..b]) {
                top += v * xb[j];
            }
            yt[i] = s * top;
            yb[i] = s * bot;
        }
    }

    /// `y = s Xᵀ x` (`p_t`: the step's values on the transposed pattern).
    fn apply_tr(&self, p_t: &[f64], s: f64, x: &[f64], y: &mut [f64]) {
        let n = self.n;
        let (xt, xb) = x.split_at(n);
        let (yt, yb) = y.split_at_mut(n);
        for j in 0..n {
            let (a, b) = (self.pattern_t.start[j], self.pattern_t.start[j + 1]);
            let (mut top, mut bot) = (0.0, 0.0);
            for (&i, &v) in self.pattern_t.col[a..b].iter().zip(&p_t[a..b]) {
                top += v * xt[i];
                bot += v * xb[i];
            }
            let (a, b) = (self.q_t.start[j], self.q_t.start[j + 1]);
            for (&i, &v) in self.q_t.col[a..b].iter().zip(&self.q_t_val[a..b]) {
                bot += v * xt[i];
            }
            yt[j] = s * top;
            yb[j] = s * bot;
        }
    }

    /// `v ← T_K(X) v` for one substep; `t`, `tmp` are scratch of length 2n.
    fn substep(&self, g: &StepGen, v: &mut [f64], t: &mut Vec<f64>, tmp: &mut Vec<f64>) {
        let m = g.plan.substeps as f64;
        t.copy_from_slice(v);
        for a in 1..=g.plan.degree {
            self.apply(&g.p, 1.0 / (m * a as f64), t, tmp);
            std::mem::swap(t, tmp);
            v.iter_mut().zip(t.iter()).for_each(|(v, t)| *v += t);
        }
    }

    /// `exp(A) v` for one step.
    pub fn step(&self, g: &StepGen, v: &[f64]) -> Vec<f64> {
        let mut v = v.to_vec();
        let (mut t, mut tmp) = (vec![0.0; v.len()], vec![0.0; v.len()]);
        for _ in 0..g.plan.substeps {
            self.substep(g, &mut v, &mut t, &mut tmp);
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor::lindblad::CMat;
    use crate::sensor::multi::{MultiQubitConfig, MultiQubitSensor, Probe};
    use crate::sensor::reference::rk4;
    use crate::sensor::task::ControlTask;
    use crate::sensor::{flatten, Noise, SensorConfig};
    use rand::Rng as _;

    pub(super) fn sensor(noise: Noise, qubits: usize, probe: Probe, time: f64) -> MultiQubitSensor {
        let base = SensorConfig {
            time,
            ..SensorConfig::with_noise(noise)
        };
        MultiQubitSensor::new(MultiQubitConfig {
            base,
            qubits,
            probe,
            ..MultiQubitConfig::default()
        })
        .unwrap()
    }

    pub(super) fn random_controls(s: &MultiQubitSensor, seed: u64, scale: f64) -> Vec<Vec<f64>> {
        let mut rng = crate::rng::rng(seed);
        (0..s.steps().unwrap())
            .map(|_| {
                (0..s.n_controls())
                    .map(|_| rng.random_range(-scale..=scale))
                    .collect()
            })
            .collect()
    }

    fn max_abs(m: &CMat) -> f64 {
        m.iter().map(|z| z.norm()).fold(0.0, f64::max)
    }

    #[test]
    fn truncation_level_matches_the_dense_kernels() {
        // The dense kernels use degree 11 with ‖X‖₁ ≤ 1/4, whose remainder is 1.2e-16.
        assert!((theta(11) - 0.25).abs() < 2e-3, "{}", theta(11));
        for k in MIN_DEGREE..=MAX_DEGREE {
            let t = theta(k);
            assert!(remainder(t, k) <= TOL && remainder(1.01 * t, k) > TOL);
        }
        for (a, b, want) in [
            (0, 0, 1.0),
            (1, 0, 0.5),
            (1, 1, 1.0 / 6.0),
            (2, 3, 2.0 * 6.0 / 720.0),
        ] {
            let beta = Taylor::new(
                &DMatrix::zeros(1, 1),
                &DMatrix::zeros(1, 1),
                &[],
                &DVector::zeros(1),
                0.1,
            )
            .beta[a * MAX_DEGREE + b];
            assert!((beta - want).abs() < 1e-15, "β_{a}{b} = {beta}");
        }
    }

    #[test]
    fn matches_a_plain_runge_kutta_reference() {
        // Two qubits for T = 5 under both noises and probes; three qubits for T = 1.
        for (noise, n, probe, time, seed) in [
            (Noise::dephasing(), 2, Probe::Product, 5.0, 1),
            (Noise::emission(), 2, Probe::Ghz, 5.0, 2),
            (Noise::dephasing(), 3, Probe::Ghz, 1.0, 3),
        ] {
            let s = sensor(noise, n, probe, time);
            let controls = random_controls(&s, seed, 1.5);
            let dynamics = s.dynamics().unwrap();
            let steps = s.steps().unwrap();
            let fs = dynamics
                .final_state(&flatten(&controls, s.n_controls()).unwrap(), steps)
                .unwrap();
            let (rho, drho) = rk4(&s.model(), s.probe(), &controls, 0.1, 100);
            let (e_rho, e_drho) = (max_abs(&(&fs.rho - &rho)), max_abs(&(&fs.drho - &drho)));
            assert!(
                e_rho < 1e-9 && e_drho < 1e-9 * max_abs(&drho),
                "n = {n}: {e_rho:e} {e_drho:e}"
            );
            let f_ref = crate::sensor::qfi::qfi(&rho, &drho);
            assert!(
                (fs.sld.qfi - f_ref).abs() < 1e-8 * f_ref,
                "{} vs {f_ref}",
                fs.sld.qfi
            );
        }
    }
}
