//! Exact piecewise-constant propagation of `(∂ωρ, ρ)` and the adjoint (GRAPE) gradient
//! of the final QFI with respect to every control amplitude.
//!
//! Step k uses the augmented generator `A_k = Δt [[L_k, ∂ωL], [0, L_k]]` with
//! `L_k = L0 + Σ_j μ_kj L_j` and propagator `M_k = exp(A_k)`. For the gradient, the
//! cotangent `g_{k+1} = ∂F/∂v_{k+1}` is carried backwards (`g_k = M_kᵀ g_{k+1}`) and
//! `∂F/∂μ_kj = tr(W_k ∂A_k/∂μ_kj)` with `W_k = L(A_k, v_k g_{k+1}ᵀ)` the Fréchet derivative
//! of the exponential: one Fréchet derivative per step, whatever the number of controls
//! (derivation in `notes.md`). A qubit runs on stack-allocated 8×8 matrices.

use nalgebra::{
    allocator::Allocator, DMatrix, DVector, DefaultAllocator, Dim, Dyn, OMatrix, OVector, U8,
};

use super::expm::{expm, expm_frechet};
use super::lindblad::{CMat, HermitianBasis, LindbladModel};
use super::qfi::{sld, Sld};
use super::SensorError;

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
    Qubit(Propagator<U8>),
    General(Propagator<Dyn>),
}

#[derive(Clone, Debug)]
struct Propagator<D: Dim>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    /// `Δt [[L0, ∂ωL], [0, L0]]`.
    a0: OMatrix<f64, D, D>,
    /// `(Δt blockdiag(L_j, L_j))ᵀ`, transposed so that `tr(W A_j) = ⟨W, A_jᵀ⟩_F`.
    a_ctrl: Vec<OMatrix<f64, D, D>>,
    a_ctrl_t: Vec<OMatrix<f64, D, D>>,
    /// `(∂x, x) = (0, x0)` at t = 0.
    v0: OVector<f64, D>,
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
    fn new(dim: D, a0: &DMatrix<f64>, a_ctrl: &[DMatrix<f64>], v0: &DVector<f64>) -> Self {
        let conv =
            |m: &DMatrix<f64>| OMatrix::<f64, D, D>::from_fn_generic(dim, dim, |i, j| m[(i, j)]);
        let a_ctrl: Vec<_> = a_ctrl.iter().map(conv).collect();
        Self {
            a0: conv(a0),
            a_ctrl_t: a_ctrl.iter().map(|m| m.transpose()).collect(),
            a_ctrl,
            v0: OVector::<f64, D>::from_fn_generic(dim, nalgebra::U1, |i, _| v0[i]),
        }
    }

    fn generator(&self, mu: &[f64]) -> OMatrix<f64, D, D> {
        let mut a = self.a0.clone();
        for (m, &u) in self.a_ctrl.iter().zip(mu) {
            if u != 0.0 {
                a.zip_apply(m, |x, y| *x += u * y);
            }
        }
        a
    }

    /// States `v_0 … v_N`.
    fn trajectory(&self, controls: &[f64], p: usize) -> Vec<OVector<f64, D>> {
        let mut out = Vec::with_capacity(controls.len() / p.max(1) + 1);
        out.push(self.v0.clone());
        for mu in controls.chunks_exact(p) {
            let m = expm(&self.generator(mu));
            let next = m * out.last().expect("non-empty");
            out.push(next);
        }
        out
    }

    fn final_state(&self, controls: &[f64], p: usize, steps: usize) -> OVector<f64, D> {
        let mut v = self.v0.clone();
        for k in 0..steps {
            let mu = if p == 0 {
                &[][..]
            } else {
                &controls[k * p..(k + 1) * p]
            };
            v = expm(&self.generator(mu)) * v;
        }
        v
    }

    /// Backward sweep from the final cotangent `g_final`; returns `∂F/∂μ` (row-major).
    fn backward(
        &self,
        controls: &[f64],
        p: usize,
        traj: &[OVector<f64, D>],
        g_final: OVector<f64, D>,
    ) -> Vec<f64> {
        let steps = traj.len() - 1;
        let mut grad = vec![0.0; steps * p];
        let mut g = g_final;
        for k in (0..steps).rev() {
            let a = self.generator(&controls[k * p..(k + 1) * p]);
            let (v, gr) = (&traj[k], &g);
            let (r, c) = a.shape_generic();
            let x = OMatrix::<f64, D, D>::from_fn_generic(r, c, |i, j| v[i] * gr[j]);
            let (m, w) = expm_frechet(&a, &x);
            for j in 0..p {
                grad[k * p + j] = w.dot(&self.a_ctrl_t[j]);
            }
            g = m.tr_mul(&g);
        }
        grad
    }
}

impl Dynamics {
    /// Dynamics of `model` with step `dt`, starting from `rho0` (its ω-derivative is 0).
    pub fn new(model: &LindbladModel, rho0: &CMat, dt: f64) -> Result<Self, SensorError> {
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
        let ops = model.superops(&basis);
        let n = basis.len();
        let mut a0 = DMatrix::zeros(2 * n, 2 * n);
        a0.view_mut((0, 0), (n, n)).copy_from(&(&ops.drift * dt));
        a0.view_mut((n, n), (n, n)).copy_from(&(&ops.drift * dt));
        a0.view_mut((0, n), (n, n)).copy_from(&(&ops.domega * dt));
        let a_ctrl: Vec<DMatrix<f64>> = ops
            .controls
            .iter()
            .map(|l| {
                let mut m = DMatrix::zeros(2 * n, 2 * n);
                m.view_mut((0, 0), (n, n)).copy_from(&(l * dt));
                m.view_mut((n, n), (n, n)).copy_from(&(l * dt));
                m
            })
            .collect();
        let mut v0 = DVector::zeros(2 * n);
        v0.rows_mut(n, n).copy_from(&basis.to_real(rho0));
        let engine = if 2 * n == 8 {
            Engine::Qubit(Propagator::new(U8, &a0, &a_ctrl, &v0))
        } else {
            Engine::General(Propagator::new(Dyn(2 * n), &a0, &a_ctrl, &v0))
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
        if controls.len() % p != 0 {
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
            Engine::Qubit(e) => e
                .trajectory(controls, p)
                .iter()
                .map(|v| v.as_slice().to_vec())
                .collect(),
            Engine::General(e) => e
                .trajectory(controls, p)
                .iter()
                .map(|v| v.as_slice().to_vec())
                .collect(),
        };
        Ok(states.iter().map(|v| self.split(v)).collect())
    }

    /// Final `(ρ, ∂ωρ)` and SLD after `steps` steps (`controls` row-major; with no
    /// controls in the model pass an empty slice).
    pub fn final_state(&self, controls: &[f64], steps: usize) -> Result<FinalState, SensorError> {
        let n = self.check(controls)?;
        if self.n_controls > 0 && n != steps {
            return Err(SensorError::InvalidControls(format!(
                "expected {steps} steps, found {n}"
            )));
        }
        let p = self.n_controls;
        let v: Vec<f64> = match &self.engine {
            Engine::Qubit(e) => e.final_state(controls, p, steps).as_slice().to_vec(),
            Engine::General(e) => e.final_state(controls, p, steps).as_slice().to_vec(),
        };
        let (rho, drho) = self.split(&v);
        let sld = sld(&rho, &drho);
        Ok(FinalState { rho, drho, sld })
    }

    /// One exact step of `(∂x, x)` with amplitudes `mu` (used by the environment).
    pub fn step_real(&self, v: &[f64], mu: &[f64]) -> Vec<f64> {
        match &self.engine {
            Engine::Qubit(e) => {
                let m = expm(&e.generator(mu));
                (m * OVector::<f64, U8>::from_column_slice(v))
                    .as_slice()
                    .to_vec()
            }
            Engine::General(e) => {
                let m = expm(&e.generator(mu));
                (m * DVector::from_column_slice(v)).as_slice().to_vec()
            }
        }
    }

    /// Initial augmented vector `(0, x0)`.
    pub fn initial_real(&self) -> Vec<f64> {
        match &self.engine {
            Engine::Qubit(e) => e.v0.as_slice().to_vec(),
            Engine::General(e) => e.v0.as_slice().to_vec(),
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
        Ok(match &self.engine {
            Engine::Qubit(e) => self.grad_impl(e, controls, p),
            Engine::General(e) => self.grad_impl(e, controls, p),
        })
    }

    fn grad_impl<D: Dim>(&self, e: &Propagator<D>, controls: &[f64], p: usize) -> (f64, Vec<f64>)
    where
        DefaultAllocator: Allocator<D, D> + Allocator<D>,
    {
        let traj = e.trajectory(controls, p);
        let last = traj.last().expect("non-empty");
        let (rho, drho) = self.split(last.as_slice());
        let s = sld(&rho, &drho);
        // ∂F/∂(∂x_a) = 2 tr(B_a L), ∂F/∂x_a = −tr(B_a L²).
        let l2 = &s.sld * &s.sld;
        let n = self.basis.len();
        let mut g = last.clone();
        for (a, b) in self.basis.mats().iter().enumerate() {
            g[a] = 2.0 * super::lindblad::trace_prod(b, &s.sld).re;
            g[n + a] = -super::lindblad::trace_prod(b, &l2).re;
        }
        (s.qfi, e.backward(controls, p, &traj, g))
    }
}
