//! Building the policy named by a preset: `qc` and `cqc` (quantum, from
//! [`crate::policy::quantum`]) or `mlp` (the classical GAIL baseline, defined here).
//!
//! Whatever the kind, the GAIL loop only sees `Box<dyn Policy>` and its named
//! [`ParamGroup`]s; [`group_lr`] maps each group name to its learning rate (table D1:
//! 0.1 for encoding λ and output weights w, 0.01 for variational ν, 3e-4 classical).

use candle_core::{Device, Result, Tensor, Var};

use super::config::{GailConfig, PolicyKind};
use super::mlp::{Activation, Mlp};
use crate::envs::Space;
use crate::policy::{ActionDist, ParamGroup, Policy};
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
    ) -> Result<Self> {
        let mut sizes = vec![obs_dim];
        sizes.extend(hidden);
        sizes.push(action.dim());
        // A small output layer starts the policy near uniform / zero mean (CleanRL uses gain 0.01).
        let net = Mlp::new(&sizes, act, 0.01, rng, dev)?;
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
    let act = Activation::parse(&p.activation)
        .ok_or_else(|| anyhow::anyhow!("policy.activation `{}`", p.activation))?;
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

fn quantum_policy(
    cfg: &GailConfig,
    _obs_dim: usize,
    _action: &Space,
    _rng: &mut Rng,
    _dev: &Device,
) -> anyhow::Result<Box<dyn Policy>> {
    anyhow::bail!(
        "policy.kind = `{:?}` needs the quantum policy layer, which this build does not have yet; use policy.kind = \"mlp\"",
        cfg.policy.kind
    )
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
