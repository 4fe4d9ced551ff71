//! The classical–quantum–classical policy (appendix D, figure D4): a classical MLP maps the
//! observation to `n` features, the VQC encodes them (eq 4) and its weighted observables give
//! the action head (eq 5–7). The circuit is differentiable with respect to its inputs, so the
//! front end trains through it. Groups: `pre` (the front end), then the QC policy's groups.

use candle_core::{Result, Tensor};

use super::quantum::QuantumPolicy;
use super::{ActionDist, ParamGroup, Policy};
use crate::nn::Mlp;

/// MLP → VQC → linear read-out.
pub struct CqcPolicy {
    pre: Mlp,
    quantum: QuantumPolicy,
}

impl CqcPolicy {
    /// `pre` must output one feature per circuit input.
    pub fn new(pre: Mlp, quantum: QuantumPolicy) -> Result<Self> {
        let (out, n) = (pre.config().output, quantum.circuit().num_inputs());
        if out != n {
            candle_core::bail!(
                "CQC policy: the front end outputs {out} features but the circuit has {n} inputs"
            );
        }
        Ok(Self { pre, quantum })
    }

    /// The quantum part (circuit, read-out, head).
    pub fn quantum(&self) -> &QuantumPolicy {
        &self.quantum
    }
}

impl Policy for CqcPolicy {
    fn dist(&self, obs: &Tensor) -> Result<ActionDist> {
        self.quantum.dist(&self.pre.forward(obs)?)
    }

    fn ledger(&self) -> Option<std::sync::Arc<crate::noise::ledger::Ledger>> {
        self.quantum.ledger()
    }

    fn param_groups(&self) -> Vec<ParamGroup> {
        let mut g = vec![ParamGroup::new("pre", self.pre.vars())];
        g.extend(self.quantum.param_groups());
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::{Activation, MlpConfig};
    use crate::policy::quantum::{Head, QuantumPolicyConfig};
    use crate::quantum::{AnsatzConfig, Convention, GradMethod};
    use candle_core::{DType, Device};

    #[test]
    fn gradients_reach_the_front_end_through_the_circuit() -> anyhow::Result<()> {
        let dev = Device::Cpu;
        let pre = Mlp::new(
            MlpConfig::new(6, &[8], 3).with_activation(Activation::Tanh),
            &mut crate::rng::rng(1),
            &dev,
        )?;
        let mut circuit = AnsatzConfig::new(3, 1, "Z0 Z1 Z2");
        circuit.convention = Convention::EncodeFirst;
        let quantum = QuantumPolicy::new(
            &QuantumPolicyConfig {
                circuit,
                head: Head::Softmax { beta: 1.0 },
                n_actions: 2,
                method: GradMethod::Adjoint,
                out_init: 1.0,
                seed: 3,
                input_scale: vec![],
            },
            &dev,
        )?;
        let p = CqcPolicy::new(pre, quantum)?;
        let names: Vec<String> = p.param_groups().iter().map(|g| g.name.clone()).collect();
        assert_eq!(names[0], "pre");
        let obs = Tensor::ones((4, 6), DType::F32, &dev)?;
        let a = Tensor::new(&[0u32, 1, 1, 0], &dev)?;
        let grads = p.dist(&obs)?.log_prob(&a)?.sum_all()?.backward()?;
        let g = grads.get(p.param_groups()[0].vars[0].as_tensor()).unwrap();
        let norm = g.sqr()?.sum_all()?.to_scalar::<f32>()?;
        assert!(norm > 1e-8, "front-end gradient norm² {norm}");
        Ok(())
    }
}
