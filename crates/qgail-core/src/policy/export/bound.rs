//! One observation bound into the parts: [`QuantumParts::evaluate`] and the OpenQASM 2.0
//! export [`QuantumParts::bound_qasm`] with its `key: JSON` header.

use std::fmt::Write as _;

use candle_core::{DType, Device, Result, Tensor};
use serde_json::json;

use super::{bad, QuantumParts};
use crate::policy::quantum::Head;
use crate::policy::ActionDist;
use crate::quantum::{batch, qasm};

impl QuantumParts {
    /// One observation's circuit inputs, noiseless **h**, and the head's output:
    /// probabilities (softmax head) or action means (Gaussian head).
    pub fn evaluate(&self, obs: &[f64]) -> Result<BoundEval> {
        if let Some(i) = obs.iter().position(|v| !v.is_finite()) {
            return Err(bad(format!(
                "observation entry {i} is {} (must be finite)",
                obs[i]
            )));
        }
        let dtype = if self.pre.is_some() {
            DType::F32
        } else {
            DType::F64
        };
        let s = Tensor::from_vec(obs.to_vec(), (1, obs.len()), &Device::Cpu)?.to_dtype(dtype)?;
        let x = self
            .circuit_inputs(&s)?
            .to_dtype(DType::F64)?
            .flatten_all()?
            .to_vec1::<f64>()?;
        let mut h = vec![0.0; self.circuit.num_outputs()];
        batch::forward(&self.circuit, &self.params, &x, 1, &mut h)
            .map_err(|e| bad(e.to_string()))?;
        let ht = Tensor::from_vec(h.clone(), (1, h.len()), &Device::Cpu)?;
        let head = match self.dist_from(&ht)? {
            ActionDist::Categorical { logits } => {
                candle_nn::ops::softmax(&logits, candle_core::D::Minus1)?
            }
            ActionDist::Gaussian { mean, .. } => mean,
        };
        Ok(BoundEval {
            inputs: x,
            expectations: h,
            head: head.flatten_all()?.to_vec1::<f64>()?,
        })
    }

    /// The circuit bound to one observation `obs` (input scale, front end and λ applied)
    /// as OpenQASM 2.0, with a header of `key: JSON` comment lines: the observation, the
    /// circuit inputs, the observables in Qiskit's label order, the read-out **w**, the
    /// head (β or log σ), the action rule, and the noiseless expectations and action
    /// probabilities (or means) qgail computes for it. `title` is the first header line.
    pub fn bound_qasm(&self, obs: &[f64], title: &str) -> Result<String> {
        let e = self.evaluate(obs)?;
        let n = self.circuit.num_qubits();
        let labels: Vec<Vec<(String, f64)>> = self
            .circuit
            .observables()
            .iter()
            .map(|o| {
                let label = |p: &crate::quantum::PauliString| -> String {
                    (0..n).rev().map(|q| p.letter(q)).collect()
                };
                o.terms.iter().map(|(c, p)| (label(p), *c)).collect()
            })
            .collect();
        let mut h = String::new();
        let mut line = |k: &str, v: serde_json::Value| {
            let _ = writeln!(h, "{k}: {v}");
        };
        line("qgail_policy", json!(title));
        line("observation", json!(obs));
        line("circuit_input", json!(e.inputs));
        line("qiskit_observables", json!(labels));
        line("readout_w", json!(self.readout()?));
        let rule = match &self.head {
            Head::Softmax { beta } => {
                line("head", json!("softmax"));
                line("beta", json!(beta));
                line("probabilities", json!(e.head));
                "v[a] = sum_k h[k] * readout_w[k][a]; pi(a|s) = softmax_a(beta * v[a]); the deterministic policy takes argmax_a v[a]"
            }
            Head::Gaussian { .. } => {
                let ls = self.log_std.as_ref().expect("Gaussian head has log_std");
                line("head", json!("gaussian"));
                line("log_std", json!(ls.to_dtype(DType::F64)?.to_vec1::<f64>()?));
                line("action_mean", json!(e.head));
                "v[a] = sum_k h[k] * readout_w[k][a]; a ~ N(v, exp(log_std)^2) per dimension; the deterministic policy takes a = v (the environment clips it to its bounds)"
            }
        };
        line("expectations", json!(e.expectations));
        line("action_rule", json!(rule));
        qasm::to_qasm_with_header(&self.circuit, &self.params, &e.inputs, &h)
            .map_err(|e| bad(e.to_string()))
    }
}

/// What [`QuantumParts::evaluate`] returns for one observation.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundEval {
    /// The circuit inputs x (after the front end and the input scale).
    pub inputs: Vec<f64>,
    /// Noiseless **h**.
    pub expectations: Vec<f64>,
    /// π(a|s) for a softmax head, the action means for a Gaussian head.
    pub head: Vec<f64>,
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::*;
    use super::*;

    #[test]
    fn bound_qasm_simulates_to_the_policy_probabilities() {
        let (p, parts) = policy(Head::Softmax { beta: 1.7 }, false);
        let s = [0.3, -1.2, 0.05];
        let text = parts.bound_qasm(&s, "test").unwrap();
        let back = qasm::parse(&text).unwrap().circuit().unwrap();
        let mut h = vec![0.0; 3];
        batch::forward(&back, &[], &[], 1, &mut h).unwrap();
        let obs = Tensor::from_vec(s.to_vec(), (1, 3), &Device::Cpu).unwrap();
        let ActionDist::Categorical { logits } = p.dist(&obs).unwrap() else {
            panic!("softmax head")
        };
        let want = candle_nn::ops::softmax(&logits, 1)
            .unwrap()
            .to_vec2::<f64>()
            .unwrap();
        let w = parts.readout().unwrap();
        let v: Vec<f64> = (0..2)
            .map(|a| (0..3).map(|k| h[k] * w[k][a]).sum())
            .collect();
        let z: f64 = v.iter().map(|x| (1.7 * x).exp()).sum();
        for a in 0..2 {
            assert!(((1.7 * v[a]).exp() / z - want[0][a]).abs() < 1e-12);
        }
        assert!(text.contains("// beta: 1.7\n"), "{text}");
        assert!(text.contains("\"ZZZ\""), "Qiskit labels: {text}");
    }
}
