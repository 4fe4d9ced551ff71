//! A trained QC or CQC policy taken out of training as plain parts: the CQC front end, the
//! circuit with its trained angles (ν, ZZ angles, encoding scales λ), the input scale, the
//! read-out **w** and the head. [`QuantumParts::bound_qasm`] binds one observation into
//! OpenQASM 2.0 with a header saying how expectations become actions;
//! [`super::noisy::NoisyPolicy`] evaluates the same parts under device noise.
//!
//! The parts compute exactly what [`QuantumPolicy`](super::QuantumPolicy) (and
//! [`CqcPolicy`](super::CqcPolicy)) compute, in the same dtypes: circuit inputs
//! x = input_scale ⊙ s (CQC: ⊙ the front end's features f(s)), **h** = ⟨O_k⟩ of the circuit
//! bound to x (eq 4–5), action values v_a = Σ_k h_k w_{k,a}, then softmax(β v) (eq 6) or
//! N(v, σ²) (eq 7).

use std::fmt::Write as _;
use std::sync::Arc;

use candle_core::{DType, Device, Result, Tensor};
use serde_json::json;

use super::quantum::{Head, QuantumPolicyConfig};
use super::{ActionDist, ParamGroup};
use crate::nn::Mlp;
use crate::quantum::{batch, qasm, Circuit};

fn bad(msg: String) -> candle_core::Error {
    candle_core::Error::Msg(msg)
}

/// The parts of a trained quantum policy (see the module docs). Clones share the front
/// end's variables.
#[derive(Clone)]
pub struct QuantumParts {
    pre: Option<Mlp>,
    circuit: Arc<Circuit>,
    params: Vec<f64>,
    input_scale: Vec<f64>,
    /// **w**, `[K, A]`, in the trained dtype.
    out: Tensor,
    head: Head,
    log_std: Option<Tensor>,
}

/// The values of group `name`'s single variable.
fn group_tensor(groups: &[ParamGroup], name: &str) -> Result<Tensor> {
    let g = groups
        .iter()
        .find(|g| g.name == name)
        .ok_or_else(|| bad(format!("the policy has no parameter group `{name}`")))?;
    match g.vars.as_slice() {
        [v] => Ok(v.as_tensor().detach()),
        _ => Err(bad(format!(
            "parameter group `{name}` must hold one tensor"
        ))),
    }
}

impl QuantumParts {
    /// The parts of the policy built from `cfg` whose trained variables are `groups` (a
    /// [`QuantumPolicy`](super::QuantumPolicy)'s or [`CqcPolicy`](super::CqcPolicy)'s
    /// `param_groups()`). A CQC policy passes its front end's architecture as `pre`; its
    /// variables are overwritten with the group `pre`.
    pub fn new(cfg: &QuantumPolicyConfig, pre: Option<Mlp>, groups: &[ParamGroup]) -> Result<Self> {
        let circuit = Arc::new(cfg.circuit.build()?);
        let mut params = Vec::with_capacity(circuit.num_params());
        for g in circuit.groups() {
            let t = group_tensor(groups, &g.name)?;
            if t.elem_count() != g.range.len() {
                return Err(bad(format!(
                    "parameter group `{}` has {} values, the circuit needs {}",
                    g.name,
                    t.elem_count(),
                    g.range.len()
                )));
            }
            params.extend(t.to_dtype(DType::F64)?.flatten_all()?.to_vec1::<f64>()?);
        }
        let (k, a) = (circuit.num_outputs(), cfg.n_actions);
        let out = group_tensor(groups, "out")?;
        if out.dims() != [k, a] {
            return Err(bad(format!(
                "read-out `out` has shape {:?}, the policy needs [{k}, {a}]",
                out.dims()
            )));
        }
        let log_std = match cfg.head {
            Head::Gaussian { .. } => {
                let ls = group_tensor(groups, "log_std")?;
                if ls.dims() != [a] {
                    return Err(bad(format!(
                        "`log_std` has shape {:?}, needs [{a}]",
                        ls.dims()
                    )));
                }
                Some(ls)
            }
            Head::Softmax { .. } => None,
        };
        let n = circuit.num_inputs();
        if !cfg.input_scale.is_empty() && cfg.input_scale.len() != n {
            return Err(bad(format!(
                "input_scale has {} entries but the circuit has {n} inputs",
                cfg.input_scale.len()
            )));
        }
        match (&pre, groups.iter().find(|g| g.name == "pre")) {
            (Some(m), Some(g)) => {
                if m.config().output != n {
                    return Err(bad(format!(
                        "the front end outputs {} features but the circuit has {n} inputs",
                        m.config().output
                    )));
                }
                let vars = m.vars();
                if vars.len() != g.vars.len() {
                    return Err(bad("the front end's layers differ from group `pre`".into()));
                }
                for (v, src) in vars.iter().zip(&g.vars) {
                    if v.dims() != src.dims() {
                        return Err(bad(format!(
                            "front-end tensor of shape {:?} where the policy has {:?}",
                            v.dims(),
                            src.dims()
                        )));
                    }
                    v.set(&src.as_tensor().to_dtype(v.dtype())?)?;
                }
            }
            (None, None) => {}
            (Some(_), None) => return Err(bad("a front end but no group `pre`".into())),
            (None, Some(_)) => {
                return Err(bad("group `pre` (a CQC policy) but no front end".into()))
            }
        }
        Ok(Self {
            pre,
            circuit,
            params,
            input_scale: cfg.input_scale.clone(),
            out,
            head: cfg.head.clone(),
            log_std,
        })
    }

    pub fn circuit(&self) -> &Arc<Circuit> {
        &self.circuit
    }
    /// Every circuit parameter (groups in circuit order).
    pub fn params(&self) -> &[f64] {
        &self.params
    }
    pub fn head(&self) -> &Head {
        &self.head
    }
    /// Columns of the observations the policy reads.
    pub fn obs_dim(&self) -> usize {
        self.pre
            .as_ref()
            .map_or(self.circuit.num_inputs(), |m| m.config().input)
    }

    /// **w** as K rows of A numbers.
    pub fn readout(&self) -> Result<Vec<Vec<f64>>> {
        self.out.to_dtype(DType::F64)?.to_vec2::<f64>()
    }

    /// The circuit inputs x `[B, n]` of observations `[B, obs_dim]`, exactly as the policy
    /// computes them: f64 observations stay f64 (QC only: the front end is f32), any other
    /// dtype becomes f32.
    pub fn circuit_inputs(&self, obs: &Tensor) -> Result<Tensor> {
        let (_, d) = obs.dims2()?;
        if d != self.obs_dim() {
            return Err(bad(format!(
                "quantum policy: observations have {d} columns, the policy reads {}",
                self.obs_dim()
            )));
        }
        let x = match &self.pre {
            Some(m) => m.forward(obs)?,
            None => obs.clone(),
        };
        let x = if x.dtype() == DType::F64 {
            x
        } else {
            x.to_dtype(DType::F32)?
        };
        if self.input_scale.is_empty() {
            return Ok(x);
        }
        let s = Tensor::from_vec(
            self.input_scale.clone(),
            (1, self.input_scale.len()),
            x.device(),
        )?;
        x.broadcast_mul(&s.to_dtype(x.dtype())?)
    }

    /// The action distribution for expectations **h** `[B, K]` (eq 5–7), in h's dtype.
    pub fn dist_from(&self, h: &Tensor) -> Result<ActionDist> {
        let v = h.matmul(&self.out.to_dtype(h.dtype())?)?;
        Ok(match (&self.head, &self.log_std) {
            (Head::Softmax { beta }, _) => ActionDist::Categorical {
                logits: (v * *beta)?,
            },
            (Head::Gaussian { .. }, Some(ls)) => ActionDist::Gaussian {
                mean: v,
                log_std: ls.to_dtype(h.dtype())?,
            },
            (Head::Gaussian { .. }, None) => unreachable!("QuantumParts::new checks log_std"),
        })
    }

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

/// Small QC and CQC policies and their parts, shared by this module's and `noisy`'s tests.
#[cfg(test)]
pub(crate) mod fixtures {
    use super::*;
    use crate::nn::{Activation, MlpConfig};
    use crate::policy::{CqcPolicy, Policy, QuantumPolicy};
    use crate::quantum::{AnsatzConfig, Convention, GradMethod};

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
}

#[cfg(test)]
mod tests {
    use super::fixtures::*;
    use super::*;
    use crate::quantum::qasm;

    #[test]
    fn parts_reproduce_the_policy_bit_for_bit() {
        for (head, cqc) in [
            (Head::Softmax { beta: 1.7 }, false),
            (Head::Softmax { beta: 0.3 }, true),
            (Head::Gaussian { log_std_init: -0.5 }, false),
        ] {
            let (p, parts) = policy(head.clone(), cqc);
            let dtypes: &[DType] = if cqc {
                &[DType::F32]
            } else {
                &[DType::F32, DType::F64]
            };
            for &dt in dtypes {
                let obs = observations(dt, cqc);
                let x = parts.circuit_inputs(&obs).unwrap();
                let h = crate::quantum::expectations(
                    &x,
                    &Tensor::from_vec(parts.params().to_vec(), parts.params().len(), &Device::Cpu)
                        .unwrap()
                        .to_dtype(dt)
                        .unwrap(),
                    parts.circuit(),
                )
                .unwrap();
                let (a, b) = (p.dist(&obs).unwrap(), parts.dist_from(&h).unwrap());
                assert_eq!(values(&a), values(&b), "{head:?} cqc={cqc} {dt:?}");
            }
        }
    }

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

    #[test]
    fn mismatched_groups_are_refused_with_the_group_named() {
        let (p, _) = policy(Head::Softmax { beta: 1.0 }, false);
        let groups = p.param_groups();
        let cfg = config(3, Head::Softmax { beta: 1.0 }, 3);
        let e = QuantumParts::new(&cfg, None, &groups)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("`out` has shape [3, 2]"), "{e}");
        let cfg = config(3, Head::Gaussian { log_std_init: 0.0 }, 2);
        let e = QuantumParts::new(&cfg, None, &groups)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("no parameter group `log_std`"), "{e}");
        let (_, parts) = policy(Head::Softmax { beta: 1.0 }, false);
        let e = parts
            .bound_qasm(&[0.0, f64::NAN, 1.0], "t")
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("entry 1 is NaN"), "{e}");
        let e = parts
            .bound_qasm(&[0.0, 1.0], "t")
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("observations have 2 columns, the policy reads 3"),
            "{e}"
        );
    }
}
