//! Building the policy named by a preset: `qc` ([`QuantumPolicy`]), `cqc` (MLP → VQC →
//! linear, defined here) or `mlp` (the classical GAIL baseline, defined here).
//!
//! Whatever the kind, the GAIL loop only sees `Box<dyn Policy>` and its named
//! [`ParamGroup`]s; [`group_lr`] maps each group name to its learning rate (table D1:
//! 0.1 for encoding λ and output weights w, 0.01 for variational ν, 3e-4 classical).

use candle_core::{Device, Result, Tensor, Var};

use super::config::{GailConfig, PolicyKind};
use super::nets;
use crate::envs::Space;
use crate::nn::{Activation, Mlp};
use crate::policy::quantum::{Head, QuantumPolicy, QuantumPolicyConfig};
use crate::policy::{ActionDist, ParamGroup, Policy};
use crate::quantum::{AnsatzConfig, GradMethod};
use crate::rng::Rng;

/// A classical MLP policy: categorical logits, or a Gaussian mean with a state-independent
/// trainable log-std (eq 7 with an MLP in place of the circuit).
pub struct MlpPolicy {
    net: Mlp,
    log_std: Option<Var>,
}

impl MlpPolicy {
    pub fn new(
        obs_dim: usize,
        action: &Space,
        hidden: &[usize],
        act: Activation,
        log_std_init: f64,
        rng: &mut Rng,
        dev: &Device,
    ) -> anyhow::Result<Self> {
        // A small output layer starts the policy near uniform / zero mean (CleanRL uses gain 0.01).
        let net = nets::mlp(obs_dim, hidden, action.dim(), act, 0.01, rng, dev)?;
        let log_std = match action {
            Space::Discrete { .. } => None,
            Space::Box { low, .. } => Some(Var::from_tensor(&Tensor::full(
                log_std_init as f32,
                low.len(),
                dev,
            )?)?),
        };
        Ok(Self { net, log_std })
    }
}

impl Policy for MlpPolicy {
    fn dist(&self, obs: &Tensor) -> Result<ActionDist> {
        let out = self.net.forward(obs)?;
        Ok(match &self.log_std {
            None => ActionDist::Categorical { logits: out },
            Some(ls) => ActionDist::Gaussian {
                mean: out,
                log_std: ls.as_tensor().clone(),
            },
        })
    }

    fn param_groups(&self) -> Vec<ParamGroup> {
        let mut g = vec![ParamGroup::new("mlp", self.net.vars())];
        if let Some(ls) = &self.log_std {
            g.push(ParamGroup::new("log_std", vec![ls.clone()]));
        }
        g
    }
}

/// Build the preset's policy for the given spaces.
pub fn build_policy(
    cfg: &GailConfig,
    obs_dim: usize,
    action: &Space,
    rng: &mut Rng,
    dev: &Device,
) -> anyhow::Result<Box<dyn Policy>> {
    let p = &cfg.policy;
    let act = nets::activation("policy.activation", &p.activation)?;
    match p.kind {
        PolicyKind::Mlp => Ok(Box::new(MlpPolicy::new(
            obs_dim,
            action,
            &p.hidden,
            act,
            p.log_std_init,
            rng,
            dev,
        )?)),
        PolicyKind::Qc | PolicyKind::Cqc => quantum_policy(cfg, obs_dim, action, rng, dev),
    }
}

/// The CQC policy (appendix D, figure D4): a classical MLP maps the observation to
/// `qubits` features, the VQC encodes them (eq 4) and its weighted observables give the
/// action head (eq 5–7). The front end's parameters form the group `pre`.
pub struct CqcPolicy {
    pre: Mlp,
    quantum: QuantumPolicy,
}

impl Policy for CqcPolicy {
    fn dist(&self, obs: &Tensor) -> Result<ActionDist> {
        self.quantum.dist(&self.pre.forward(obs)?)
    }

    fn param_groups(&self) -> Vec<ParamGroup> {
        let mut g = vec![ParamGroup::new("pre", self.pre.vars())];
        g.extend(self.quantum.param_groups());
        g
    }
}

fn parse_enum<T: serde::de::DeserializeOwned>(key: &str, value: &str) -> anyhow::Result<T> {
    serde_json::from_value(serde_json::Value::String(value.into()))
        .map_err(|_| anyhow::anyhow!("config key `{key}`: unknown value `{value}`"))
}

/// The circuit and head of the QC / CQC policy from the preset.
pub fn quantum_config(
    cfg: &GailConfig,
    inputs: usize,
    action: &Space,
    seed: u64,
) -> anyhow::Result<QuantumPolicyConfig> {
    let p = &cfg.policy;
    let circuit = AnsatzConfig {
        qubits: inputs,
        layers: p.layers,
        convention: parse_enum("policy.convention", &p.convention)?,
        entangler: parse_enum("policy.entangler", &p.entangler)?,
        topology: parse_enum("policy.topology", &p.topology)?,
        final_entangler: None,
        observables: p.observables.clone(),
        freeze_lambda: !p.train_scaling,
        lambda_value: 1.0,
    };
    let head = match action {
        Space::Discrete { .. } => Head::Softmax { beta: p.beta },
        Space::Box { .. } => Head::Gaussian {
            log_std_init: p.log_std_init,
        },
    };
    let method = if p.shots > 0 {
        GradMethod::Shots {
            shots: p.shots as u64,
            seed,
        }
    } else {
        GradMethod::parse(&p.grad_method)
            .map_err(|e| anyhow::anyhow!("config key `policy.grad_method`: {e}"))?
    };
    Ok(QuantumPolicyConfig {
        circuit,
        head,
        n_actions: action.dim(),
        method,
        out_init: p.out_init,
        seed,
        input_scale: p.input_scale.clone(),
    })
}

fn quantum_policy(
    cfg: &GailConfig,
    obs_dim: usize,
    action: &Space,
    rng: &mut Rng,
    dev: &Device,
) -> anyhow::Result<Box<dyn Policy>> {
    let p = &cfg.policy;
    let seed: u64 = rand::Rng::random(rng);
    let qubits = if p.kind == PolicyKind::Qc {
        if p.qubits == 0 {
            obs_dim
        } else {
            p.qubits
        }
    } else {
        p.qubits
    };
    if p.kind == PolicyKind::Qc && qubits != obs_dim {
        anyhow::bail!("config key `policy.qubits`: the QC policy encodes observation i on qubit i, so it needs {obs_dim} qubits for {}, got {qubits} (use kind = \"cqc\" to compress)", cfg.env);
    }
    let qc = quantum_config(cfg, qubits, action, seed)?;
    let quantum =
        QuantumPolicy::new(&qc, dev).map_err(|e| anyhow::anyhow!("quantum policy: {e}"))?;
    if p.kind == PolicyKind::Qc {
        return Ok(Box::new(quantum));
    }
    let act = nets::activation("policy.activation", &p.activation)?;
    let pre = nets::mlp(obs_dim, &p.hidden, qubits, act, 1.0, rng, dev)?;
    Ok(Box::new(CqcPolicy { pre, quantum }))
}

/// Each policy group with its Adam settings: the group's learning rate (× `lr_scale`) and the
/// policy's element-wise clip and norm bound (section 5.1: one optimizer per group).
pub fn group_optimizers(
    cfg: &GailConfig,
    policy: &dyn Policy,
    lr_scale: f64,
) -> Vec<(ParamGroup, crate::nn::AdamConfig)> {
    let p = &cfg.policy;
    policy
        .param_groups()
        .into_iter()
        .map(|g| {
            let lr = group_lr(cfg, &g.name) * lr_scale;
            (g, nets::adam(lr, p.clip_value, p.max_grad_norm, 0.0))
        })
        .collect()
}

/// Learning rate, element-wise clip and norm bound of a policy parameter group.
pub fn group_lr(cfg: &GailConfig, group: &str) -> f64 {
    let p = &cfg.policy;
    match group {
        "var" | "ent" => p.lr_var,
        "enc" | "scaling" | "lambda" => p.lr_enc,
        "out" | "w" | "log_std" if p.kind != PolicyKind::Mlp => p.lr_out,
        _ => p.lr_mlp,
    }
}
