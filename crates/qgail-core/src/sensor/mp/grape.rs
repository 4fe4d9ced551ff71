//! GRAPE for several parameters: minimise `Tr(W F⁻¹)` at T with the exact adjoint gradient
//! ([`MpSensor::bound_and_gradient`]) by the single-parameter GRAPE's restarts, start and box
//! bound ([`crate::sensor::grape`]).
//!
//! A line search may try controls where F is singular (the bound is infinite there); such a
//! point gets the value +∞, which the strong-Wolfe search rejects by shortening the step.

use nalgebra::DMatrix;
use rayon::prelude::*;

use super::super::grape::{check_options, minimise_restart, GrapeOptions};
use super::super::lbfgs::Stop;
use super::super::task::ControlTask;
use super::super::SensorError;
use super::fisher::weighted_bound;
use super::task::MpSensor;

/// Outcome of one restart.
#[derive(Clone, Debug)]
pub struct MpRestart {
    /// `Tr(W F⁻¹)` reached.
    pub bound: f64,
    pub iterations: usize,
    pub evaluations: usize,
    pub stop: Stop,
}

/// Result of [`grape_mp`].
#[derive(Clone, Debug)]
pub struct MpGrapeResult {
    /// Optimal controls, one row per step.
    pub controls: Vec<Vec<f64>>,
    /// `Tr(W F⁻¹)` of `controls`.
    pub bound: f64,
    /// The QFI matrix of `controls`.
    pub fisher: DMatrix<f64>,
    /// `Tr(W F⁻¹)` and the QFI matrix without control.
    pub no_control_bound: f64,
    pub no_control_fisher: DMatrix<f64>,
    /// Index of the best restart.
    pub best_restart: usize,
    pub restarts: Vec<MpRestart>,
}

/// Minimise `Tr(W F⁻¹)` over piecewise-constant controls; `on_restart` is called as each
/// restart finishes. Deterministic for a given seed, whatever the number of threads.
pub fn grape_mp(
    task: &MpSensor,
    opts: &GrapeOptions,
    on_restart: &(dyn Fn(&MpRestart) + Sync),
) -> Result<MpGrapeResult, SensorError> {
    let sensor = task.sensor();
    let steps = check_options(sensor, opts)?;
    let p = sensor.n_controls();
    let zeros = vec![0.0; steps * p];
    let nc = task.final_state(&zeros)?;
    let no_control_bound = weighted_bound(&nc.fisher.f, task.weights(), "uncontrolled QFI matrix")?;
    let objective = |mu: &[f64]| match task.bound_and_gradient(mu) {
        Ok(v) => v,
        Err(_) => (f64::INFINITY, vec![0.0; mu.len()]),
    };
    let runs: Vec<(Vec<f64>, MpRestart)> = (0..opts.restarts)
        .into_par_iter()
        .map(|r| {
            let (controls, rep) = minimise_restart(sensor, opts, r, steps, &objective);
            let out = MpRestart {
                bound: rep.f,
                iterations: rep.iterations,
                evaluations: rep.evaluations,
                stop: rep.stop,
            };
            on_restart(&out);
            (controls, out)
        })
        .collect();
    let best = (0..runs.len())
        .min_by(|&a, &b| runs[a].1.bound.total_cmp(&runs[b].1.bound))
        .expect("at least one restart");
    let state = task.final_state(&runs[best].0)?;
    let bound = weighted_bound(&state.fisher.f, task.weights(), "QFI matrix")?;
    Ok(MpGrapeResult {
        controls: runs[best].0.chunks_exact(p).map(|c| c.to_vec()).collect(),
        bound,
        fisher: state.fisher.f,
        no_control_bound,
        no_control_fisher: nc.fisher.f,
        best_restart: best,
        restarts: runs.into_iter().map(|r| r.1).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor::mp::Params;
    use crate::sensor::{MultiQubitConfig, MultiQubitSensor};

    #[test]
    fn grape_lowers_the_bound_below_no_control() {
        let cfg = MultiQubitConfig {
            params: Params::OmegaEta,
            ..MultiQubitConfig::default()
        };
        let task = MpSensor::with_default_weights(MultiQubitSensor::new(cfg).unwrap()).unwrap();
        let mut opts = GrapeOptions {
            restarts: 2,
            ..GrapeOptions::default()
        };
        opts.lbfgs.max_iter = 40;
        let r = grape_mp(&task, &opts, &|_| {}).unwrap();
        assert!(
            r.bound < 0.9 * r.no_control_bound,
            "{} vs {}",
            r.bound,
            r.no_control_bound
        );
        assert!(r.restarts.iter().all(|x| x.bound >= r.bound - 1e-12));
        assert!(r.controls.iter().flatten().all(|u| u.abs() <= 4.0));
    }
}
