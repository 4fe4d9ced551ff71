//! The parameter-shift rule (eq 21): for a gate exp(−iθP/2),
//! ∂⟨O⟩/∂θ = ½(⟨O⟩(θ + π/2) − ⟨O⟩(θ − π/2)), exact for every rotation and RZZ gate.
//! Each gate occurrence is shifted separately; a gate angle θ = λ·s_i passes ∂/∂θ on to
//! λ and s_i by the chain rule. Runs on the gate-by-gate simulator of [`crate::quantum::reference::state`],
//! so it is also an independent check of the adjoint kernels.

use rayon::prelude::*;

use crate::quantum::batch::Vjp;
use crate::quantum::circuit::Circuit;
use crate::quantum::gates::Angle;
use crate::quantum::reference::state::simulate;
use crate::quantum::QuantumError;

const HALF_PI: f64 = std::f64::consts::FRAC_PI_2;

/// `∂h_k/∂θ_g` for every differentiable gate g of one sample, by ±π/2 shifts of `eval`:
/// a list of (gate index, per-observable derivatives).
pub fn gate_derivatives(
    c: &Circuit,
    mut eval: impl FnMut(Option<(usize, f64)>) -> Vec<f64>,
) -> Vec<(usize, Vec<f64>)> {
    c.primitives()
        .iter()
        .enumerate()
        .filter(|(_, g)| g.angle().is_some_and(|a| !matches!(a, Angle::Const(_))))
        .map(|(gi, _)| {
            let plus = eval(Some((gi, HALF_PI)));
            let minus = eval(Some((gi, -HALF_PI)));
            (
                gi,
                plus.iter()
                    .zip(&minus)
                    .map(|(p, m)| 0.5 * (p - m))
                    .collect(),
            )
        })
        .collect()
}

/// Exact expectations of one sample with an optional gate shift.
pub fn exact_eval(
    c: &Circuit,
    params: &[f64],
    inputs: &[f64],
    shift: Option<(usize, f64)>,
) -> Vec<f64> {
    let psi = simulate(c, params, inputs, shift);
    c.observables()
        .iter()
        .map(|o| o.expectation(&psi))
        .collect()
}

/// Full Jacobians of one sample: `(dh/dparams [K][P], dh/dinputs [K][n_inputs])`.
pub fn jacobian_one(
    c: &Circuit,
    params: &[f64],
    inputs: &[f64],
    eval: impl FnMut(Option<(usize, f64)>) -> Vec<f64>,
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let k = c.num_outputs();
    let mut jp = vec![vec![0.0; c.num_params()]; k];
    let mut ji = vec![vec![0.0; c.num_inputs()]; k];
    for (gi, d) in gate_derivatives(c, eval) {
        let a = c.primitives()[gi].angle().expect("differentiable gate");
        for (o, dk) in d.iter().enumerate() {
            a.accumulate(*dk, params, inputs, &mut jp[o], &mut ji[o]);
        }
    }
    (jp, ji)
}

/// Parameter-shift VJP for a batch (same contract as [`crate::quantum::batch::vjp`]).
pub fn vjp(
    c: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
    cot: &[f64],
) -> Result<Vjp, QuantumError> {
    vjp_with(c, params, inputs, batch, cot, &|_, p, x, sh| {
        exact_eval(c, p, x, sh)
    })
}

/// Evaluator of one (possibly shifted) circuit run: `(sample index, params, inputs, shift, ) → h`.
/// The shot estimator passes a per-sample stateful closure through [`vjp_with`].
pub type Eval<'a> = dyn Fn(usize, &[f64], &[f64], Option<(usize, f64)>) -> Vec<f64> + Sync + 'a;

/// Parameter-shift VJP with a custom evaluator (exact or shot-estimated). The evaluator
/// is called for each sample first unshifted, then for every (gate, ±π/2) in gate order.
pub fn vjp_with(
    c: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
    cot: &[f64],
    eval: &Eval,
) -> Result<Vjp, QuantumError> {
    let b = c.check_call(inputs, params)?;
    let (ni, k, np) = (c.num_inputs(), c.num_outputs(), c.num_params());
    if ni > 0 && b != batch {
        return Err(QuantumError::InputShape {
            n_inputs: ni,
            len: inputs.len(),
        });
    }
    if cot.len() != batch * k {
        return Err(QuantumError::Invalid(format!(
            "cotangent: expected {batch} × {k} values, got {}",
            cot.len()
        )));
    }
    if let Some(i) = cot.iter().position(|v| !v.is_finite()) {
        return Err(QuantumError::NonFinite {
            what: format!("cotangent {i}"),
        });
    }
    let per: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> = (0..batch)
        .into_par_iter()
        .map(|i| {
            let x = &inputs[i * ni..(i + 1) * ni];
            let h = eval(i, params, x, None);
            let (jp, ji) = jacobian_one(c, params, x, |sh| eval(i, params, x, sh));
            let w = &cot[i * k..(i + 1) * k];
            let mut dp = vec![0.0; np];
            let mut di = vec![0.0; ni];
            for o in 0..k {
                dp.iter_mut().zip(&jp[o]).for_each(|(d, j)| *d += w[o] * j);
                di.iter_mut().zip(&ji[o]).for_each(|(d, j)| *d += w[o] * j);
            }
            (h, dp, di)
        })
        .collect();
    let mut r = Vjp::zeros(c, batch);
    for (i, (h, dp, di)) in per.into_iter().enumerate() {
        r.out[i * k..(i + 1) * k].copy_from_slice(&h);
        r.dparams.iter_mut().zip(dp).for_each(|(d, v)| *d += v);
        r.dinputs[i * ni..(i + 1) * ni].copy_from_slice(&di);
    }
    Ok(r)
}
