//! GRAPE: maximise the final QFI `F(T)` over piecewise-constant controls with the exact
//! adjoint gradient ([`Dynamics::qfi_and_gradient`]) and L-BFGS, from several seeded
//! random starts run in parallel.
//!
//! The bound `|μ| ≤ b` is imposed by the smooth change of variables `μ = b sin(θ/b)`
//! (`dμ/dθ = cos(θ/b)`), so the optimiser is unconstrained, covers exactly the box the
//! environment clips to, and `μ ≈ θ` for small amplitudes. With no bound, `μ = θ`.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use rand::Rng as _;
use rayon::prelude::*;

use super::dynamics::Dynamics;
use super::lbfgs::{minimize, LbfgsOptions, Stop};
use super::lindblad::{trace_prod, CMat};
use super::task::ControlTask;
use super::SensorError;

/// GRAPE hyperparameters.
#[derive(Clone, Debug)]
pub struct GrapeOptions {
    /// Independent random starts (run in parallel; the best is returned).
    pub restarts: usize,
    /// Base seed; restart `r` draws its start from stream `r` of this seed.
    pub seed: u64,
    /// Start each restart from the drift-cancelling controls ([`drift_cancelling`];
    /// μ3 = −ω0/2 for the dephasing preset) instead of zero.
    pub cancel_drift: bool,
    /// Each initial amplitude is the centre plus uniform noise in
    /// `[-init_scale, init_scale]` (kept within 0.9 × bound).
    pub init_scale: f64,
    /// L-BFGS settings.
    pub lbfgs: LbfgsOptions,
}

impl Default for GrapeOptions {
    fn default() -> Self {
        Self {
            restarts: 4,
            seed: 0,
            cancel_drift: true,
            init_scale: 0.2,
            lbfgs: LbfgsOptions::default(),
        }
    }
}

/// Outcome of one restart.
#[derive(Clone, Debug)]
pub struct RestartReport {
    pub qfi: f64,
    pub iterations: usize,
    pub evaluations: usize,
    pub stop: Stop,
}

/// Result of [`grape`].
#[derive(Clone, Debug)]
pub struct GrapeResult {
    /// Optimal controls, one row per step, one column per control Hamiltonian.
    pub controls: Vec<Vec<f64>>,
    /// Final QFI reached by `controls`.
    pub qfi: f64,
    /// Final QFI without control.
    pub no_control_qfi: f64,
    /// Noiseless limit of eq 36 ([`ControlTask::noiseless_limit`]; T² for the qubit, (nT)²
    /// for n qubits).
    pub noiseless_limit: f64,
    /// Index of the best restart.
    pub best_restart: usize,
    /// Every restart, in order.
    pub restarts: Vec<RestartReport>,
}

/// Constant amplitudes `c` minimising `‖H0 + Σ_j c_j H_j‖` (Hilbert–Schmidt, traceless
/// parts): the controls that cancel as much of the free evolution as they can.
pub fn drift_cancelling<T: ControlTask + ?Sized>(cfg: &T) -> Vec<f64> {
    let model = cfg.model();
    let d = model.dim();
    let traceless = |m: &CMat| m - CMat::identity(d, d) * (m.trace() / Complex64::from(d as f64));
    let hs: Vec<CMat> = model.controls.iter().map(traceless).collect();
    let h0 = traceless(&model.h0);
    let p = hs.len();
    let gram = DMatrix::from_fn(p, p, |j, k| trace_prod(&hs[j], &hs[k]).re);
    let rhs = DVector::from_fn(p, |j, _| -trace_prod(&hs[j], &h0).re);
    let c = gram
        .svd(true, true)
        .solve(&rhs, 1e-12)
        .unwrap_or_else(|_| DVector::zeros(p));
    c.iter().map(|&v| cfg.clip(v)).collect()
}

/// `μ(θ)` and `dμ/dθ` for the bound.
fn map(theta: f64, bound: Option<f64>) -> (f64, f64) {
    match bound {
        Some(b) => ((theta / b).sin() * b, (theta / b).cos()),
        None => (theta, 1.0),
    }
}

/// Objective of one restart: the value to *minimise* at amplitudes `μ` and its gradient in μ.
pub(super) type Objective<'a> = dyn Fn(&[f64]) -> (f64, Vec<f64>) + Sync + 'a;

/// One seeded restart of L-BFGS on `objective` (drift-cancelling start plus noise, the box
/// bound by `μ = b sin(θ/b)`); returns the controls and L-BFGS's report (`f` is the minimum).
pub(super) fn minimise_restart<T: ControlTask + ?Sized>(
    cfg: &T,
    opts: &GrapeOptions,
    r: usize,
    steps: usize,
    objective: &Objective,
) -> (Vec<f64>, super::lbfgs::LbfgsReport) {
    let p = cfg.n_controls();
    let mut rng = crate::rng::stream(opts.seed, r as u64);
    let cap = cfg.bound().map_or(f64::INFINITY, |b| 0.9 * b);
    let centre = if opts.cancel_drift {
        drift_cancelling(cfg)
    } else {
        vec![0.0; p]
    };
    let theta0: Vec<f64> = (0..steps * p)
        .map(|i| {
            let noise: f64 = rng.random_range(-1.0..=1.0) * opts.init_scale;
            let mu = (centre[i % p] + noise).clamp(-cap, cap);
            match cfg.bound() {
                Some(b) => b * (mu / b).asin(),
                None => mu,
            }
        })
        .collect();
    let mut mu = vec![0.0; steps * p];
    let mut dmu = vec![0.0; steps * p];
    let fg = |theta: &[f64], g: &mut [f64]| -> f64 {
        for i in 0..theta.len() {
            (mu[i], dmu[i]) = map(theta[i], cfg.bound());
        }
        let (f, grad) = objective(&mu);
        for i in 0..theta.len() {
            g[i] = grad[i] * dmu[i];
        }
        f
    };
    let rep = minimize(fg, theta0, &opts.lbfgs);
    let controls: Vec<f64> = rep.x.iter().map(|&t| map(t, cfg.bound()).0).collect();
    (controls, rep)
}

fn run_restart<T: ControlTask + ?Sized>(
    dynamics: &Dynamics,
    cfg: &T,
    opts: &GrapeOptions,
    r: usize,
    steps: usize,
) -> (Vec<f64>, RestartReport) {
    // Maximise F: minimise −F (negation is exact, so this is the same iteration as before).
    let objective = |mu: &[f64]| {
        let (f, grad) = dynamics
            .qfi_and_gradient(mu)
            .expect("finite controls of the right shape");
        (-f, grad.iter().map(|g| -g).collect::<Vec<f64>>())
    };
    let (controls, rep) = minimise_restart(cfg, opts, r, steps, &objective);
    let report = RestartReport {
        qfi: -rep.f,
        iterations: rep.iterations,
        evaluations: rep.evaluations,
        stop: rep.stop,
    };
    (controls, report)
}

/// Check GRAPE's options and the memory the restarts keep; returns `T/Δt`.
pub(super) fn check_options<T: ControlTask + ?Sized>(
    cfg: &T,
    opts: &GrapeOptions,
) -> Result<usize, SensorError> {
    if opts.restarts == 0 {
        return Err(SensorError::InvalidConfig {
            field: "restarts".into(),
            reason: "must be ≥ 1".into(),
        });
    }
    if !(opts.init_scale.is_finite() && opts.init_scale >= 0.0) {
        return Err(SensorError::InvalidConfig {
            field: "init_scale".into(),
            reason: format!("must be ≥ 0, is {}", opts.init_scale),
        });
    }
    let steps = cfg.steps()?;
    // Every restart's controls are kept until the best is chosen.
    let kept = opts.restarts as f64 * steps as f64;
    crate::limits::check_alloc(
        "restarts × steps (controls kept)",
        kept,
        8 * cfg.n_controls(),
    )
    .map_err(|e| SensorError::InvalidConfig {
        field: "restarts".into(),
        reason: e.to_string(),
    })?;
    Ok(steps)
}

/// Run GRAPE on the task `cfg` (the one-qubit [`super::SensorConfig`] or the n-qubit
/// [`super::multi::MultiQubitSensor`]); `on_restart` is called as each restart finishes (for
/// progress bars). Deterministic for a given seed, whatever the number of threads.
pub fn grape_with_progress<T: ControlTask + ?Sized>(
    cfg: &T,
    opts: &GrapeOptions,
    on_restart: &(dyn Fn(&RestartReport) + Sync),
) -> Result<GrapeResult, SensorError> {
    let steps = check_options(cfg, opts)?;
    let dynamics = cfg.dynamics()?;
    let runs: Vec<(Vec<f64>, RestartReport)> = (0..opts.restarts)
        .into_par_iter()
        .map(|r| {
            let out = run_restart(&dynamics, cfg, opts, r, steps);
            on_restart(&out.1);
            out
        })
        .collect();
    let best = (0..runs.len())
        .max_by(|&a, &b| runs[a].1.qfi.total_cmp(&runs[b].1.qfi))
        .expect("at least one restart");
    let p = dynamics.n_controls();
    let controls: Vec<Vec<f64>> = runs[best].0.chunks_exact(p).map(|c| c.to_vec()).collect();
    let qfi = dynamics.final_state(&runs[best].0, steps)?.sld.qfi;
    let no_control_qfi = dynamics.final_state(&vec![0.0; steps * p], steps)?.sld.qfi;
    Ok(GrapeResult {
        controls,
        qfi,
        no_control_qfi,
        noiseless_limit: cfg.noiseless_limit(),
        best_restart: best,
        restarts: runs.into_iter().map(|r| r.1).collect(),
    })
}

/// Run GRAPE on the task `cfg` (see [`grape_with_progress`]).
pub fn grape<T: ControlTask + ?Sized>(
    cfg: &T,
    opts: &GrapeOptions,
) -> Result<GrapeResult, SensorError> {
    grape_with_progress(cfg, opts, &|_| {})
}
