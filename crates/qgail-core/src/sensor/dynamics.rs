//! Exact piecewise-constant propagation of `(∂ωρ, ρ)` and the adjoint (GRAPE) gradient
//! of the final QFI with respect to every control amplitude.
//!
//! Step k uses the augmented generator `A_k = Δt [[L_k, ∂ωL], [0, L_k]]` with
//! `L_k = L0 + Σ_j μ_kj L_j` and propagator `M_k = exp(A_k)`. For the gradient, the
//! cotangent `g_{k+1} = ∂F/∂v_{k+1}` is carried backwards (`g_k = M_kᵀ g_{k+1}`) and
//! `∂F/∂μ_kj = tr(W_k ∂A_k/∂μ_kj)` with `W_k = L(A_k, v_k g_{k+1}ᵀ)` the Fréchet derivative
//! of the exponential: one Fréchet derivative per step, whatever the number of controls
//! (derivation in `notes.md`). The generator is block upper-triangular, so exponentials
//! and Fréchet derivatives are computed blockwise ([`super::block`]); a qubit runs on
//! stack-allocated 4×4 blocks. Larger systems (n ≥ 2 qubits) run by default on
//! [`super::taylor`], which applies the same exponentials to vectors over sparse
//! superoperators instead of forming them ([`Kernel`]).

use nalgebra::{
    allocator::Allocator, DMatrix, DVector, DefaultAllocator, Dim, Dyn, OMatrix, OVector, U4,
};

use super::block::{expm_frechet_tri_rank1, expm_tri, Pair, Tri};
use super::lindblad::{CMat, HermitianBasis, LindbladModel};
use super::qfi::{sld, Sld};
use super::taylor::{Scratch, Taylor};
use super::SensorError;

/// Which propagation kernel [`Dynamics`] uses. Both compute the step exponentials to double
/// precision; they differ in cost.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// Dense blockwise exponentials for a qubit (4×4 stack blocks, the paper's sensor),
    /// [`Kernel::Taylor`] for every other dimension.
    Auto,
    /// Dense blockwise exponentials and Fréchet derivatives ([`super::block`]).
    Dense,
    /// Taylor substeps on vectors over sparse superoperators ([`super::taylor`]).
    Taylor,
}

/// Exact dynamics of a controlled Lindblad model with a fixed step Δt.
#[derive(Clone, Debug)]
pub struct Dynamics {
    basis: HermitianBasis,
    n_controls: usize,
    dt: f64,
    engine: Engine,
}

#[derive(Clone, Debug)]
enum Engine {
    Qubit(Box<Propagator<U4>>),
    General(Propagator<Dyn>),
    Taylor(Box<Taylor>),
}

#[derive(Clone, Debug)]
struct Propagator<D: Dim>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    /// `Δt [[L0, ∂ωL], [0, L0]]` as blocks.
    a0: Tri<D>,
    /// `Δt L_j`, and transposed so that `tr(W L_j) = ⟨W, L_jᵀ⟩_F`.
    l_ctrl: Vec<OMatrix<f64, D, D>>,
    l_ctrl_t: Vec<OMatrix<f64, D, D>>,
    /// `(∂x, x) = (0, x0)` at t = 0.
    v0: Pair<D>,
}

/// Final state and QFI of a control sequence, with the SLD.
#[derive(Clone, Debug)]
pub struct FinalState {
    pub rho: CMat,
    pub drho: CMat,
    pub sld: Sld,
}

impl<D: Dim> Propagator<D>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    fn new(
        dim: D,
        l0: &DMatrix<f64>,
        dl: &DMatrix<f64>,
        l_ctrl: &[DMatrix<f64>],
        x0: &DVector<f64>,
        dt: f64,
    ) -> Self {
        let conv = |m: &DMatrix<f64>| {
            OMatrix::<f64, D, D>::from_fn_generic(dim, dim, |i, j| m[(i, j)] * dt)
        };
        let l_ctrl: Vec<_> = l_ctrl.iter().map(conv).collect();
        Self {
            a0: Tri {
                p: conv(l0),
                q: conv(dl),
            },
            l_ctrl_t: l_ctrl.iter().map(|m| m.transpose()).collect(),
            l_ctrl,
            v0: (
                OVector::<f64, D>::zeros_generic(dim, nalgebra::U1),
                OVector::<f64, D>::from_fn_generic(dim, nalgebra::U1, |i, _| x0[i]),
            ),
        }
    }

    fn generator(&self, mu: &[f64]) -> Tri<D> {
        let mut a = self.a0.clone();
        for (m, &u) in self.l_ctrl.iter().zip(mu) {
            if u != 0.0 {
                a.p.zip_apply(m, |x, y| *x += u * y);
            }
        }
        a
    }

    /// States `v_0 … v_N`.
    fn trajectory(&self, controls: &[f64], p: usize) -> Vec<Pair<D>> {
        let mut out = Vec::with_capacity(controls.len() / p.max(1) + 1);
        out.push(self.v0.clone());
        for mu in controls.chunks_exact(p) {
            let next = expm_tri(&self.generator(mu)).mul_vec(out.last().expect("non-empty"));
            out.push(next);
        }
        out
    }

    fn final_state(&self, controls: &[f64], p: usize, steps: usize) -> Pair<D> {
        let mut v = self.v0.clone();
        for k in 0..steps {
            let mu = if p == 0 {
                &[][..]
            } else {
                &controls[k * p..(k + 1) * p]
            };
            v = expm_tri(&self.generator(mu)).mul_vec(&v);
        }
        v
    }

    /// Backward sweep from the final cotangent `g_final`; returns `∂F/∂μ` (row-major).
    fn backward(&self, controls: &[f64], p: usize, traj: &[Pair<D>], g_final: Pair<D>) -> Vec<f64> {
        let steps = traj.len() - 1;
        let mut grad = vec![0.0; steps * p];
        let mut g = g_final;
        for k in (0..steps).rev() {
            let a = self.generator(&controls[k * p..(k + 1) * p]);
            let (m, w) = expm_frechet_tri_rank1(&a, &traj[k], &g);
            // ∂A/∂μ_j = blockdiag(Δt L_j, Δt L_j): tr(W ∂A) = ⟨W11 + W22, (Δt L_j)ᵀ⟩.
            let diag = &w.a11 + &w.a22;
            for j in 0..p {
                grad[k * p + j] = diag.dot(&self.l_ctrl_t[j]);
            }
            g = m.tr_mul_vec(&g);
        }
        grad
    }
}

fn concat<D: Dim>(v: &Pair<D>) -> Vec<f64>
where
    DefaultAllocator: Allocator<D>,
{
    v.0.iter().chain(v.1.iter()).copied().collect()
}

fn split_pair<D: Dim>(dim: D, v: &[f64]) -> Pair<D>
where
    DefaultAllocator: Allocator<D>,
{
    let n = v.len() / 2;
    (
        OVector::<f64, D>::from_fn_generic(dim, nalgebra::U1, |i, _| v[i]),
        OVector::<f64, D>::from_fn_generic(dim, nalgebra::U1, |i, _| v[n + i]),
    )
}

/// States `v_0 … v_N` on the Taylor kernel.
fn taylor_trajectory(e: &Taylor, controls: &[f64], p: usize) -> Vec<Vec<f64>> {
    let mut out = vec![e.initial()];
    for mu in controls.chunks_exact(p) {
        let next = e.step(&e.generator(mu), out.last().expect("non-empty"));
        out.push(next);
    }
    out
}

impl Dynamics {
    /// Dynamics of `model` with step `dt`, starting from `rho0` (its ω-derivative is 0).
    pub fn new(model: &LindbladModel, rho0: &CMat, dt: f64) -> Result<Self, SensorError> {
        Self::with_kernel(model, rho0, dt, Kernel::Auto)
    }

    /// [`Self::new`] on a chosen kernel.
    pub fn with_kernel(
        model: &LindbladModel,
        rho0: &CMat,
        dt: f64,
        kernel: Kernel,
    ) -> Result<Self, SensorError> {
        Self::build(model, rho0, dt, kernel, None)
    }

    /// [`Self::new`] for another parameter θ: the augmented vector carries `∂θx` instead of
    /// `∂ωx`, with `dl` the real superoperator `∂θL` (in the basis of [`HermitianBasis::new`])
    /// in place of `∂ωL`. ρ itself evolves exactly as with [`Self::new`].
    pub fn with_derivative(
        model: &LindbladModel,
        rho0: &CMat,
        dt: f64,
        dl: &DMatrix<f64>,
    ) -> Result<Self, SensorError> {
        Self::build(model, rho0, dt, Kernel::Auto, Some(dl))
    }

    fn build(
        model: &LindbladModel,
        rho0: &CMat,
        dt: f64,
        kernel: Kernel,
        dl: Option<&DMatrix<f64>>,
    ) -> Result<Self, SensorError> {
        model.validate()?;
        let d = model.dim();
        if rho0.nrows() != d || rho0.ncols() != d {
            return Err(SensorError::InvalidModel {
                field: "rho0".into(),
                reason: format!("must be {d}×{d}"),
            });
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SensorError::InvalidModel {
                field: "dt".into(),
                reason: format!("must be > 0, is {dt}"),
            });
        }
        let basis = HermitianBasis::new(d);
        let mut ops = model.superops(&basis);
        let n = basis.len();
        if let Some(dl) = dl {
            if dl.shape() != (n, n) {
                return Err(SensorError::InvalidModel {
                    field: "dl".into(),
                    reason: format!("must be {n}×{n}"),
                });
            }
            ops.domega = dl.clone();
        }
        let x0 = basis.to_real(rho0);
        let engine = if kernel == Kernel::Taylor || (kernel == Kernel::Auto && n != 4) {
            Engine::Taylor(Box::new(Taylor::new(
                &ops.drift,
                &ops.domega,
                &ops.controls,
                &x0,
                dt,
            )))
        } else if n == 4 {
            Engine::Qubit(Box::new(Propagator::new(
                U4,
                &ops.drift,
                &ops.domega,
                &ops.controls,
                &x0,
                dt,
            )))
        } else {
            Engine::General(Propagator::new(
                Dyn(n),
                &ops.drift,
                &ops.domega,
                &ops.controls,
                &x0,
                dt,
            ))
        };
        Ok(Self {
            basis,
            n_controls: model.controls.len(),
            dt,
            engine,
        })
    }

    /// Number of control amplitudes per step.
    pub fn n_controls(&self) -> usize {
        self.n_controls
    }

    /// Step length Δt.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The real basis used for `ρ`.
    pub fn basis(&self) -> &HermitianBasis {
        &self.basis
    }

    fn check(&self, controls: &[f64]) -> Result<usize, SensorError> {
        let p = self.n_controls;
        if p == 0 {
            return Ok(controls.len());
        }
        if !controls.len().is_multiple_of(p) {
            return Err(SensorError::InvalidControls(format!(
                "{} amplitudes is not a whole number of steps of {p} controls",
                controls.len()
            )));
        }
        if let Some(i) = controls.iter().position(|u| !u.is_finite()) {
            return Err(SensorError::InvalidControls(format!(
                "step {} control {} is {} (must be finite)",
                i / p,
                i % p,
                controls[i]
            )));
        }
        Ok(controls.len() / p)
    }

    fn split(&self, v: &[f64]) -> (CMat, CMat) {
        let n = self.basis.len();
        (self.basis.from_real(&v[n..]), self.basis.from_real(&v[..n]))
    }

    /// `(ρ, ∂ωρ)` from the augmented real vector `(∂x, x)`.
    pub fn unpack(&self, v: &[f64]) -> (CMat, CMat) {
        self.split(v)
    }

    /// `(ρ_k, ∂ωρ_k)` at every step `k = 0..=N` of `controls` (row-major, N·p values).
    pub fn trajectory(&self, controls: &[f64]) -> Result<Vec<(CMat, CMat)>, SensorError> {
        self.check(controls)?;
        let p = self.n_controls.max(1);
        let states: Vec<Vec<f64>> = match &self.engine {
            Engine::Qubit(e) => e.trajectory(controls, p).iter().map(concat).collect(),
            Engine::General(e) => e.trajectory(controls, p).iter().map(concat).collect(),
            Engine::Taylor(e) => taylor_trajectory(e, controls, p),
        };
        Ok(states.iter().map(|v| self.split(v)).collect())
    }

    /// Final `(ρ, ∂ωρ)` and SLD after `steps` steps (`controls` row-major; with no
    /// controls in the model pass an empty slice).
    pub fn final_state(&self, controls: &[f64], steps: usize) -> Result<FinalState, SensorError> {
        let v = self.final_real(controls, steps)?;
        let (rho, drho) = self.split(&v);
        let sld = sld(&rho, &drho);
        Ok(FinalState { rho, drho, sld })
    }

    /// Final augmented vector `(∂x, x)` after `steps` steps (see [`Self::final_state`]).
    pub fn final_real(&self, controls: &[f64], steps: usize) -> Result<Vec<f64>, SensorError> {
        let n = self.check(controls)?;
        if self.n_controls > 0 && n != steps {
            return Err(SensorError::InvalidControls(format!(
                "expected {steps} steps, found {n}"
            )));
        }
        let p = self.n_controls;
        let v: Vec<f64> = match &self.engine {
            Engine::Qubit(e) => concat(&e.final_state(controls, p, steps)),
            Engine::General(e) => concat(&e.final_state(controls, p, steps)),
            Engine::Taylor(e) => {
                let mut v = e.initial();
                for k in 0..steps {
                    let mu = if p == 0 {
                        &[][..]
                    } else {
                        &controls[k * p..(k + 1) * p]
                    };
                    v = e.step(&e.generator(mu), &v);
                }
                v
            }
        };
        Ok(v)
    }

    /// One exact step of `(∂x, x)` with amplitudes `mu` (used by the environment).
    pub fn step_real(&self, v: &[f64], mu: &[f64]) -> Vec<f64> {
        match &self.engine {
            Engine::Qubit(e) => concat(&expm_tri(&e.generator(mu)).mul_vec(&split_pair(U4, v))),
            Engine::General(e) => {
                concat(&expm_tri(&e.generator(mu)).mul_vec(&split_pair(Dyn(v.len() / 2), v)))
            }
            Engine::Taylor(e) => e.step(&e.generator(mu), v),
        }
    }

    /// Initial augmented vector `(0, x0)`.
    pub fn initial_real(&self) -> Vec<f64> {
        match &self.engine {
            Engine::Qubit(e) => concat(&e.v0),
            Engine::General(e) => concat(&e.v0),
            Engine::Taylor(e) => e.initial(),
        }
    }

    /// Final QFI and its exact gradient `∂F/∂μ_kj` (row-major like `controls`).
    pub fn qfi_and_gradient(&self, controls: &[f64]) -> Result<(f64, Vec<f64>), SensorError> {
        self.check(controls)?;
        let p = self.n_controls;
        if p == 0 {
            return Err(SensorError::InvalidControls(
                "the model has no controls".into(),
            ));
        }
        Ok(self.pullback(controls, p, |last| self.final_cotangent(last)))
    }

    /// Vector–Jacobian product: `Σ_a g_a ∂v_a(T)/∂μ_kj` for a cotangent `g_final` of the
    /// final augmented vector `(∂x, x)` (row-major like `controls`). Lets an objective of
    /// several derivative vectors (the QFI matrix, [`super::mp`]) reuse the adjoint sweep.
    pub fn vjp(&self, controls: &[f64], g_final: &[f64]) -> Result<Vec<f64>, SensorError> {
        self.check(controls)?;
        let p = self.n_controls;
        if p == 0 || g_final.len() != 2 * self.basis.len() {
            return Err(SensorError::InvalidControls(format!(
                "the cotangent must have {} entries and the model controls",
                2 * self.basis.len()
            )));
        }
        Ok(self.pullback(controls, p, |_| (0.0, g_final.to_vec())).1)
    }

    fn pullback(
        &self,
        controls: &[f64],
        p: usize,
        cot: impl FnOnce(&[f64]) -> (f64, Vec<f64>),
    ) -> (f64, Vec<f64>) {
        match &self.engine {
            Engine::Qubit(e) => self.grad_impl(e, controls, p, cot),
            Engine::General(e) => self.grad_impl(e, controls, p, cot),
            Engine::Taylor(e) => self.grad_taylor(e, controls, p, cot),
        }
    }

    /// The cotangent `∂F/∂(∂x, x)` of the final state and the QFI.
    fn final_cotangent(&self, last: &[f64]) -> (f64, Vec<f64>) {
        let (rho, drho) = self.split(last);
        let s = sld(&rho, &drho);
        // ∂F/∂(∂x_a) = 2 tr(B_a L), ∂F/∂x_a = −tr(B_a L²).
        let l2 = &s.sld * &s.sld;
        let n = self.basis.len();
        let mut g = vec![0.0; 2 * n];
        for (a, b) in self.basis.mats().iter().enumerate() {
            g[a] = 2.0 * super::lindblad::trace_prod(b, &s.sld).re;
            g[n + a] = -super::lindblad::trace_prod(b, &l2).re;
        }
        (s.qfi, g)
    }

    fn grad_taylor(
        &self,
        e: &Taylor,
        controls: &[f64],
        p: usize,
        cot: impl FnOnce(&[f64]) -> (f64, Vec<f64>),
    ) -> (f64, Vec<f64>) {
        let traj = taylor_trajectory(e, controls, p);
        let (qfi, mut g) = cot(traj.last().expect("non-empty"));
        let steps = traj.len() - 1;
        let mut grad = vec![0.0; steps * p];
        let mut scratch = Scratch::default();
        for k in (0..steps).rev() {
            let mu = &controls[k * p..(k + 1) * p];
            let out = &mut grad[k * p..(k + 1) * p];
            g = e.step_back(&e.generator(mu), &traj[k], &g, out, &mut scratch);
        }
        (qfi, grad)
    }

    fn grad_impl<D: Dim>(
        &self,
        e: &Propagator<D>,
        controls: &[f64],
        p: usize,
        cot: impl FnOnce(&[f64]) -> (f64, Vec<f64>),
    ) -> (f64, Vec<f64>)
    where
        DefaultAllocator: Allocator<D, D> + Allocator<D>,
    {
        let traj = e.trajectory(controls, p);
        let last = traj.last().expect("non-empty");
        let (qfi, g) = cot(&concat(last));
        let g = split_pair(last.0.shape_generic().0, &g);
        (qfi, e.backward(controls, p, &traj, g))
    }
}
