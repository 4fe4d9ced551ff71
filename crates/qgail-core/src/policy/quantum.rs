//! The quantum policy (QC): the VQC of eq 1–5 followed by a classical linear read-out **w**.
//!
//! **h** = (⟨O_1⟩, …, ⟨O_K⟩) is computed by [`crate::quantum::expectations_with`];
//! the action values are ⟨O_a⟩ = Σ_k h_k w_{k,a} (eq 5, so ∂/∂w = **h**). Heads:
//! - discrete: π(a|s) = softmax_a(β ⟨O_a⟩) with temperature β (eq 6);
//! - continuous: N(⟨O_a⟩, σ_a²) with a trainable log σ_a per action dimension (eq 7).
//!
//! Trainable groups (only those that exist): `var` (rotations ν), `ent` (ZZ angles),
//! `enc` (encoding scales λ; absent when frozen), `out` (**w**, `[K, A]`), `log_std`.
//! Every group is its own f32 [`Var`], initialised from qgail's seeded RNG: ν and ZZ
//! angles uniform in [0, 2π), λ = 1, **w** uniform in [−out_init, out_init],
//! log σ = `log_std_init`. For the CQC architecture feed the classical network's output
//! to [`Policy::dist`]: the circuit is differentiable with respect to its inputs.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use candle_core::{DType, Device, Result, Tensor, Var};
use rand::Rng as _;
use serde::{Deserialize, Serialize};

use super::{ActionDist, ParamGroup, Policy};
use crate::noise::ledger::Ledger;
use crate::noise::op::NoisyDevice;
use crate::quantum::{expectations_with, AnsatzConfig, Circuit, Convention, GradMethod};

/// The action head.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Head {
    /// Softmax over β⟨O_a⟩ (eq 6).
    Softmax { beta: f64 },
    /// Gaussian N(⟨O_a⟩, σ_a²) (eq 7); log σ starts at `log_std_init`.
    Gaussian { log_std_init: f64 },
}

/// Everything that defines a [`QuantumPolicy`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuantumPolicyConfig {
    /// The circuit; its qubit count must equal the observation (or feature) dimension.
    pub circuit: AnsatzConfig,
    pub head: Head,
    /// Number of discrete actions, or of continuous action dimensions.
    pub n_actions: usize,
    /// Gradient method of the circuit (adjoint by default).
    #[serde(default)]
    pub method: GradMethod,
    /// Half-width of the uniform initialisation of **w**.
    #[serde(default = "default_out_init")]
    pub out_init: f64,
    /// Seed of the initial weights.
    #[serde(default)]
    pub seed: u64,
    /// Fixed factor per observation feature, applied before the encoding (empty: all 1).
    /// A feature whose range is far below one radian (MountainCar's velocity, ±0.07) is
    /// otherwise nearly invisible to RX(λ s) with λ starting at 1.
    #[serde(default)]
    pub input_scale: Vec<f64>,
}

fn default_out_init() -> f64 {
    1.0
}

/// The QC policy; see the module docs.
pub struct QuantumPolicy {
    circuit: Arc<Circuit>,
    groups: Vec<(String, Var)>,
    out: Var,
    log_std: Option<Var>,
    head: Head,
    method: GradMethod,
    calls: AtomicU64,
    /// `config.input_scale` as `[1, n_inputs]` rows in f32 and f64 (the two observation
    /// dtypes `dist` accepts), built once; `None`: all 1.
    input_scale: Option<(Tensor, Tensor)>,
    /// Training under noise: the circuit runs on this simulated device instead
    /// ([`crate::noise::op`]).
    noise: Option<NoisyDevice>,
}

fn bad(msg: String) -> candle_core::Error {
    candle_core::Error::Msg(msg)
}

impl QuantumPolicy {
    /// Validate the config, build the circuit and initialise the weights.
    pub fn new(cfg: &QuantumPolicyConfig, device: &Device) -> Result<Self> {
        if cfg.circuit.convention == Convention::Paper && cfg.circuit.layers == 1 {
            return Err(bad("circuit.layers = 1 with the paper convention has no encoding layer, so the policy would ignore its observation; use convention = \"encode-first\"".into()));
        }
        if cfg.n_actions == 0 {
            return Err(bad("n_actions must be at least 1".into()));
        }
        match cfg.head {
            Head::Softmax { beta } if !(beta.is_finite() && beta > 0.0) => {
                return Err(bad(format!("head.beta = {beta} must be a positive number")))
            }
            Head::Gaussian { log_std_init } if !log_std_init.is_finite() => {
                return Err(bad("head.log_std_init must be finite".into()))
            }
            _ => {}
        }
        if !(cfg.out_init.is_finite() && cfg.out_init >= 0.0) {
            return Err(bad(format!(
                "out_init = {} must be a non-negative number",
                cfg.out_init
            )));
        }
        let circuit = Arc::new(cfg.circuit.build()?);
        let n = circuit.num_inputs();
        if !cfg.input_scale.is_empty() && cfg.input_scale.len() != n {
            return Err(bad(format!(
                "input_scale has {} entries but the circuit has {n} inputs",
                cfg.input_scale.len()
            )));
        }
        if let Some(x) = cfg.input_scale.iter().find(|x| !x.is_finite()) {
            return Err(bad(format!("input_scale entry {x} must be finite")));
        }
        let input_scale = if cfg.input_scale.is_empty() {
            None
        } else {
            let s64 = Tensor::from_vec(cfg.input_scale.clone(), (1, n), device)?;
            Some((s64.to_dtype(DType::F32)?, s64))
        };
        let p0 = circuit.init_params(cfg.seed);
        let mut groups = Vec::new();
        for g in circuit.groups() {
            let v: Vec<f32> = p0[g.range.clone()].iter().map(|&x| x as f32).collect();
            groups.push((g.name.clone(), Var::from_vec(v, g.range.len(), device)?));
        }
        let (k, a) = (circuit.num_outputs(), cfg.n_actions);
        let mut rng = crate::rng::stream(cfg.seed, 1);
        let w: Vec<f32> = (0..k * a)
            .map(|_| (cfg.out_init * (2.0 * rng.random::<f64>() - 1.0)) as f32)
            .collect();
        let out = Var::from_vec(w, (k, a), device)?;
        let log_std = match cfg.head {
            Head::Gaussian { log_std_init } => {
                Some(Var::from_vec(vec![log_std_init as f32; a], a, device)?)
            }
            Head::Softmax { .. } => None,
        };
        Ok(Self {
            circuit,
            groups,
            out,
            log_std,
            head: cfg.head.clone(),
            method: cfg.method.clone(),
            calls: AtomicU64::new(0),
            input_scale,
            noise: None,
        })
    }

    /// The same policy with its circuit on a noisy device: the expectations and their
    /// gradient come from [`crate::noise::op::expectations`] (the policy's own `method` is
    /// then unused).
    pub fn with_noise(self, device: NoisyDevice) -> Self {
        Self {
            noise: Some(device),
            ..self
        }
    }

    /// The noisy device, if the policy has one.
    pub fn noise(&self) -> Option<&NoisyDevice> {
        self.noise.as_ref()
    }

    /// The circuit.
    pub fn circuit(&self) -> &Arc<Circuit> {
        &self.circuit
    }

    /// All circuit parameters as one `[P]` tensor (groups concatenated in circuit order).
    pub fn circuit_params(&self) -> Result<Tensor> {
        let parts: Vec<&Tensor> = self.groups.iter().map(|(_, v)| v.as_tensor()).collect();
        Tensor::cat(&parts, 0)
    }

    /// **h** for a batch `[B, n]` → `[B, K]`, in the graph.
    pub fn expectations(&self, obs: &Tensor) -> Result<Tensor> {
        if let Some(device) = &self.noise {
            return crate::noise::op::expectations(
                obs,
                &self.circuit_params()?,
                &self.circuit,
                device,
            );
        }
        let method = match &self.method {
            GradMethod::Shots { shots, seed } => {
                // A fresh pair of seeds (forward, backward) for every call.
                let c = self.calls.fetch_add(1, Ordering::Relaxed);
                GradMethod::Shots {
                    shots: *shots,
                    seed: seed.wrapping_add(2 * c),
                }
            }
            m => m.clone(),
        };
        expectations_with(obs, &self.circuit_params()?, &self.circuit, &method)
    }

    /// Action values ⟨O_a⟩ = **h** · **w**, `[B, A]`.
    pub fn action_values(&self, obs: &Tensor) -> Result<Tensor> {
        let h = self.expectations(obs)?;
        h.matmul(&self.out.as_tensor().to_dtype(h.dtype())?)
    }
}

impl Policy for QuantumPolicy {
    fn dist(&self, obs: &Tensor) -> Result<ActionDist> {
        let n = self.circuit.num_inputs();
        let (_, d) = obs.dims2()?;
        if d != n {
            return Err(bad(format!(
                "quantum policy: observations have {d} columns but the circuit has {n} qubits"
            )));
        }
        let obs = if obs.dtype() == DType::F64 {
            obs.clone()
        } else {
            obs.to_dtype(DType::F32)?
        };
        let obs = match &self.input_scale {
            None => obs,
            Some((s32, s64)) => {
                obs.broadcast_mul(if obs.dtype() == DType::F64 { s64 } else { s32 })?
            }
        };
        let v = self.action_values(&obs)?;
        Ok(match (&self.head, &self.log_std) {
            (Head::Softmax { beta }, _) => ActionDist::Categorical {
                logits: (v * *beta)?,
            },
            (Head::Gaussian { .. }, Some(ls)) => ActionDist::Gaussian {
                mean: v,
                log_std: ls.as_tensor().to_dtype(obs.dtype())?,
            },
            _ => unreachable!("Gaussian head without log_std"),
        })
    }

    fn ledger(&self) -> Option<Arc<Ledger>> {
        self.noise.as_ref().map(|d| d.ledger.clone())
    }

    fn param_groups(&self) -> Vec<ParamGroup> {
        let mut g: Vec<ParamGroup> = self
            .groups
            .iter()
            .map(|(n, v)| ParamGroup::new(n.clone(), vec![v.clone()]))
            .collect();
        g.push(ParamGroup::new("out", vec![self.out.clone()]));
        if let Some(ls) = &self.log_std {
            g.push(ParamGroup::new("log_std", vec![ls.clone()]));
        }
        g
    }
}
