//! The parameter-shift rule (eq 21) on noisy expectations: the gradient a device can
//! estimate. For a gate exp(−iθP/2) followed by θ-independent channels, h(θ) is still
//! a + b cos θ + c sin θ, so ∂h/∂θ = ½(h(θ + π/2) − h(θ − π/2)) holds exactly under noise
//! (`gradient.md`). Every shifted circuit is simulated by [`super::estimate_shifted`] with
//! the given [`Simulation`]: exact (density matrix), trajectories, and with finite shots
//! each shifted circuit pays its own `shots` per measurement basis.
//!
//! Seeding: run r (r = 0 unshifted, 2g + 1 and 2g + 2 for gate g shifted by +π/2 and −π/2)
//! uses the simulation seed `rng::stream(seed, r)`'s first draw, and row i of that run draws
//! from `rng::stream(seed_r, i)` ([`super::estimate`]), so the estimate depends on the seed,
//! the row and the run, never on the thread count or the order of evaluation.

use rand::Rng as _;

use super::adjoint::check_batch;
use super::{estimate_shifted, NoiseError, NoiseModel, Simulation};
use crate::quantum::batch::Vjp;
use crate::quantum::gates::Angle;
use crate::quantum::Circuit;

const HALF_PI: f64 = std::f64::consts::FRAC_PI_2;

/// The gates whose angle is differentiated (trainable or encoded), in circuit order.
pub fn shifted_gates(c: &Circuit) -> Vec<usize> {
    c.primitives()
        .iter()
        .enumerate()
        .filter(|(_, g)| g.angle().is_some_and(|a| !matches!(a, Angle::Const(_))))
        .map(|(i, _)| i)
        .collect()
}

/// Circuit executions of one [`vjp`] per row: the unshifted run and two per shifted gate.
pub fn runs_per_row(c: &Circuit) -> u64 {
    1 + 2 * shifted_gates(c).len() as u64
}

/// The simulation of run `r` (the module docs' seeding).
fn run_sim(sim: &Simulation, r: u64) -> Simulation {
    sim.with_seed(crate::rng::stream(sim.seed(), r).random())
}

/// **h** and its parameter-shift VJP for a batch (the contract of
/// [`crate::quantum::batch::vjp`]), every run simulated under `model` with `sim`.
pub fn vjp(
    c: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
    cot: &[f64],
    model: &NoiseModel,
    sim: &Simulation,
) -> Result<Vjp, NoiseError> {
    check_batch(c, params, inputs, batch, cot)?;
    let (ni, k) = (c.num_inputs(), c.num_outputs());
    let mut r = Vjp::zeros(c, batch);
    let h = estimate_shifted(c, params, inputs, batch, model, &run_sim(sim, 0), None)?;
    r.out.copy_from_slice(&h.values);
    for g in shifted_gates(c) {
        let run = |d: f64, idx: u64| {
            let s = run_sim(sim, idx);
            estimate_shifted(c, params, inputs, batch, model, &s, Some((g, d)))
        };
        let plus = run(HALF_PI, 2 * g as u64 + 1)?.values;
        let minus = run(-HALF_PI, 2 * g as u64 + 2)?.values;
        let angle = c.primitives()[g]
            .angle()
            .expect("a shifted gate has an angle");
        for i in 0..batch {
            let rows = i * k..(i + 1) * k;
            let d: f64 = (plus[rows.clone()].iter())
                .zip(&minus[rows.clone()])
                .zip(&cot[rows])
                .map(|((p, m), w)| w * 0.5 * (p - m))
                .sum();
            let x = &inputs[i * ni..(i + 1) * ni];
            angle.accumulate(
                d,
                params,
                x,
                &mut r.dparams,
                &mut r.dinputs[i * ni..(i + 1) * ni],
            );
        }
    }
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantum::AnsatzConfig;

    #[test]
    fn exact_shifts_match_the_adjoint_sweep() {
        let c = AnsatzConfig::new(3, 2, "Z0 Z1 + 0.5*X2").build().unwrap();
        let p = c.init_params(2);
        let x = [0.3, -0.7, 1.1, 0.2, 0.5, -0.4];
        let cot = [0.7, -1.2];
        let m =
            NoiseModel::parse("depolarizing:0.05/0.1,amplitude-damping:0.03,readout:0.02").unwrap();
        let sh = vjp(&c, &p, &x, 2, &cot, &m, &Simulation::density_matrix()).unwrap();
        let adj = super::super::adjoint::vjp(&c, &p, &x, 2, &cot, &m).unwrap();
        for (a, b) in sh
            .dparams
            .iter()
            .chain(&sh.dinputs)
            .chain(&sh.out)
            .zip(adj.dparams.iter().chain(&adj.dinputs).chain(&adj.out))
        {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
        assert_eq!(runs_per_row(&c), 1 + 2 * shifted_gates(&c).len() as u64);
    }
}
