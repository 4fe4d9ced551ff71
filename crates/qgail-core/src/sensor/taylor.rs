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

use nalgebra::{DMatrix, DVector};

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

/// A sparse matrix in compressed rows, with the row of every entry.
#[derive(Clone, Debug, Default)]
struct Csr {
    start: Vec<usize>,
    row: Vec<usize>,
    col: Vec<usize>,
}

impl Csr {
    /// The union of the nonzero patterns of `mats` (all n×n).
    fn union(n: usize, mats: &[&DMatrix<f64>]) -> Self {
        let mut s = Csr {
            start: vec![0],
            ..Default::default()
        };
        for i in 0..n {
            for j in 0..n {
                if mats.iter().any(|m| m[(i, j)] != 0.0) {
                    s.row.push(i);
                    s.col.push(j);
                }
            }
            s.start.push(s.col.len());
        }
        s
    }

    /// The transposed pattern, and for each of its entries the index of the same entry here.
    fn transpose(&self) -> (Self, Vec<usize>) {
        let mut order: Vec<usize> = (0..self.col.len()).collect();
        order.sort_by_key(|&e| (self.col[e], self.row[e]));
        let n = self.start.len() - 1;
        let mut t = Csr {
            start: vec![0; n + 1],
            row: order.iter().map(|&e| self.col[e]).collect(),
            col: order.iter().map(|&e| self.row[e]).collect(),
        };
        for &r in &t.row {
            t.start[r + 1] += 1;
        }
        for i in 0..n {
            t.start[i + 1] += t.start[i];
        }
        (t, order)
    }

    /// Values of `m` on the pattern (entries outside it must be zero).
    fn values(&self, m: &DMatrix<f64>) -> Vec<f64> {
        self.row
            .iter()
            .zip(&self.col)
            .map(|(&i, &j)| m[(i, j)])
            .collect()
    }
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
    use super::*;
    use crate::sensor::dynamics::{Dynamics, Kernel};
    use crate::sensor::lindblad::{CMat, LindbladModel};
    use crate::sensor::multi::{MultiQubitConfig, MultiQubitSensor, Probe};
    use crate::sensor::task::ControlTask;
    use crate::sensor::{flatten, Noise, SensorConfig};
    use num_complex::Complex64;
    use proptest::prelude::*;
    use rand::Rng as _;

    fn c(x: f64) -> Complex64 {
        Complex64::new(x, 0.0)
    }

    fn sensor(noise: Noise, qubits: usize, probe: Probe, time: f64) -> MultiQubitSensor {
        let base = SensorConfig {
            time,
            ..SensorConfig::with_noise(noise)
        };
        MultiQubitSensor::new(MultiQubitConfig {
            base,
            qubits,
            probe,
        })
        .unwrap()
    }

    fn random_controls(s: &MultiQubitSensor, seed: u64, scale: f64) -> Vec<Vec<f64>> {
        let mut rng = crate::rng::rng(seed);
        (0..s.steps().unwrap())
            .map(|_| {
                (0..s.n_controls())
                    .map(|_| rng.random_range(-scale..=scale))
                    .collect()
            })
            .collect()
    }

    /// The Lindblad right-hand side (eq 25, 30) on a complex matrix, written out:
    /// `−i[H, ρ] + Σ_k γ_k (A_k ρ A_k† − ½{A_k†A_k, ρ})`.
    fn lindblad_rhs(model: &LindbladModel, h: &CMat, rho: &CMat) -> CMat {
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
    fn rk4(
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
