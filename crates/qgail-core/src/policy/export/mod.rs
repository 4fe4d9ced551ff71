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

use std::sync::Arc;

use candle_core::{DType, Result, Tensor};

use super::quantum::{Head, QuantumPolicyConfig};
use super::{ActionDist, ParamGroup};
use crate::nn::Mlp;
use crate::quantum::Circuit;

mod bound;
pub use bound::BoundEval;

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
}

#[cfg(test)]
pub(crate) mod fixtures;

#[cfg(test)]
mod tests {
    use super::fixtures::*;
    use super::*;
    use candle_core::Device;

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
