//! A trained quantum policy on a noisy device: [`NoisyPolicy`] computes the circuit's
//! expectations **h** with [`crate::noise::expectations`] (depolarizing and amplitude-damping
//! channels after every gate, readout flips, finite shots; exact density matrix or
//! trajectories) instead of the exact state vector, and turns them into actions with the
//! trained read-out and head ([`QuantumParts`]). Forward only: it has no trainable groups.
//!
//! Every [`Policy::dist`] call draws its noise and shots from its own seed, the `c`-th call
//! using the first value of `rng::stream(seed, c)`, so an evaluation (one call per
//! environment step) is reproducible from `seed` and does not depend on thread counts.

use std::sync::atomic::{AtomicU64, Ordering};

use candle_core::{DType, Result, Tensor};
use rand::Rng as _;

use super::export::QuantumParts;
use super::{ActionDist, Policy};
use crate::noise::{self, NoiseModel, Simulation};

/// A QC or CQC policy whose circuit runs under `model` and `sim` (see the module docs).
pub struct NoisyPolicy {
    parts: QuantumParts,
    model: NoiseModel,
    sim: Simulation,
    calls: AtomicU64,
}

impl NoisyPolicy {
    pub fn new(parts: QuantumParts, model: NoiseModel, sim: Simulation) -> Self {
        Self {
            parts,
            model,
            sim,
            calls: AtomicU64::new(0),
        }
    }

    pub fn parts(&self) -> &QuantumParts {
        &self.parts
    }
    pub fn model(&self) -> &NoiseModel {
        &self.model
    }
    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    /// Noisy **h** `[B, K]` for circuit inputs `x` `[B, n]`, in x's dtype.
    pub fn expectations(&self, x: &Tensor) -> Result<Tensor> {
        let (b, _) = x.dims2()?;
        let flat = x.to_dtype(DType::F64)?.flatten_all()?.to_vec1::<f64>()?;
        let c = self.calls.fetch_add(1, Ordering::Relaxed);
        let sim = self
            .sim
            .with_seed(crate::rng::stream(self.sim.seed(), c).random());
        let circuit = self.parts.circuit();
        let h = noise::expectations(circuit, self.parts.params(), &flat, b, &self.model, &sim)
            .map_err(|e| candle_core::Error::Msg(format!("noisy policy: {e}")))?;
        Tensor::from_vec(h, (b, circuit.num_outputs()), x.device())?.to_dtype(x.dtype())
    }
}

impl Policy for NoisyPolicy {
    fn dist(&self, obs: &Tensor) -> Result<ActionDist> {
        let x = self.parts.circuit_inputs(obs)?;
        self.parts.dist_from(&self.expectations(&x)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::export::fixtures::{observations, policy, values};
    use crate::policy::quantum::Head;

    fn noisy(parts: QuantumParts, model: &str) -> NoisyPolicy {
        NoisyPolicy::new(
            parts,
            NoiseModel::parse(model).unwrap(),
            Simulation::density_matrix(),
        )
    }

    #[test]
    fn ideal_noise_gives_the_plain_policy_and_full_depolarizing_a_uniform_one() {
        for cqc in [false, true] {
            let (p, parts) = policy(Head::Softmax { beta: 1.3 }, cqc);
            let obs = observations(DType::F32, cqc);
            let ideal = noisy(parts, "none");
            assert_eq!(
                values(&p.dist(&obs).unwrap()),
                values(&ideal.dist(&obs).unwrap())
            );
            let (_, parts) = policy(Head::Softmax { beta: 1.3 }, cqc);
            // ρ = I/2ⁿ after the last gate on every qubit: every Pauli string averages to 0.
            let mixed = noisy(parts, "depolarizing:1");
            for row in values(&mixed.dist(&obs).unwrap()) {
                assert!(row.iter().all(|v| v.abs() < 1e-7), "{row:?}");
            }
        }
    }

    #[test]
    fn each_call_draws_fresh_shots_and_a_seed_repeats_them() {
        let run = || {
            let (_, parts) = policy(Head::Gaussian { log_std_init: 0.0 }, false);
            let sim = Simulation::density_matrix()
                .with_shots(50)
                .unwrap()
                .with_seed(4);
            let p = NoisyPolicy::new(parts, NoiseModel::ideal(), sim);
            let obs = observations(DType::F64, false);
            let a = values(&p.dist(&obs).unwrap());
            (a, values(&p.dist(&obs).unwrap()))
        };
        let (a, b) = run();
        assert_ne!(a, b, "two calls, two shot samples");
        assert_eq!((a, b), run());
    }
}
