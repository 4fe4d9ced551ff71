//! Small QC and CQC policies and their parts, shared by this module's and `noisy`'s tests.

use super::*;
use crate::nn::{Activation, MlpConfig};
use crate::policy::{CqcPolicy, Policy, QuantumPolicy};
use crate::quantum::{AnsatzConfig, Convention, GradMethod};
use candle_core::{DType, Device, Tensor};

pub fn config(qubits: usize, head: Head, n_actions: usize) -> QuantumPolicyConfig {
    let obs: Vec<String> = (0..qubits).map(|q| format!("Z{q}")).collect();
    let mut circuit = AnsatzConfig::new(qubits, 2, &obs.join(" "));
    circuit.observables = vec![obs.join(" "), "Z0".into(), "0.5*X1 + Y0".into()];
    circuit.convention = Convention::EncodeFirst;
    circuit.freeze_lambda = false;
    QuantumPolicyConfig {
        circuit,
        head,
        n_actions,
        method: GradMethod::Adjoint,
        out_init: 1.0,
        seed: 11,
        input_scale: (0..qubits).map(|i| 0.5 + i as f64).collect(),
    }
}

fn front(seed: u64) -> Mlp {
    let cfg = MlpConfig::new(5, &[6], 3).with_activation(Activation::Tanh);
    Mlp::new(cfg, &mut crate::rng::rng(seed), &Device::Cpu).unwrap()
}

/// A trained-looking QC (`cqc = false`) or CQC policy on 3 qubits and its parts
/// (a CQC front end of other initial weights receives the policy's).
pub fn policy(head: Head, cqc: bool) -> (Box<dyn Policy>, QuantumParts) {
    let cfg = config(3, head, 2);
    let q = QuantumPolicy::new(&cfg, &Device::Cpu).unwrap();
    let p: Box<dyn Policy> = if cqc {
        Box::new(CqcPolicy::new(front(1), q).unwrap())
    } else {
        Box::new(q)
    };
    let pre = cqc.then(|| front(2));
    let parts = QuantumParts::new(&cfg, pre, &p.param_groups()).unwrap();
    (p, parts)
}

pub fn observations(dtype: DType, cqc: bool) -> Tensor {
    let d = if cqc { 5 } else { 3 };
    let v: Vec<f64> = (0..4 * d)
        .map(|i| ((i * 7 % 11) as f64 - 5.0) / 4.0)
        .collect();
    Tensor::from_vec(v, (4, d), &Device::Cpu)
        .unwrap()
        .to_dtype(dtype)
        .unwrap()
}

pub fn values(d: &ActionDist) -> Vec<Vec<f64>> {
    let t = match d {
        ActionDist::Categorical { logits } => logits,
        ActionDist::Gaussian { mean, .. } => mean,
    };
    t.to_dtype(DType::F64).unwrap().to_vec2().unwrap()
}
