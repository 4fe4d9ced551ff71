//! Policies as the RL algorithms see them.
//!
//! PPO, DQN and (Q)GAIL depend only on the [`Policy`] trait: a classical MLP, the
//! quantum circuit policy (QC) and the classical–quantum–classical policy (CQC) are
//! interchangeable. A policy maps a batch of observations to an [`ActionDist`] inside
//! candle's autograd graph and exposes its trainable variables as named
//! [`ParamGroup`]s, so each group can get its own optimizer, learning rate and
//! gradient clipping (paper section 5.1, appendix D).

pub mod cqc;
pub mod dist;
pub mod export;
pub mod mlp;
pub mod noisy;
pub mod quantum;

pub use cqc::CqcPolicy;
pub use dist::ActionDist;
pub use mlp::{MlpInit, MlpPolicy, MlpPolicyConfig};
pub use quantum::{QuantumPolicy, QuantumPolicyConfig};

use candle_core::{Result, Tensor};

pub use crate::nn::ParamGroup;

/// A stochastic policy π(a|s).
pub trait Policy: Send + Sync {
    /// Action distribution for a batch of observations `obs` of shape `[B, obs_dim]`
    /// (dtype f32), differentiable with respect to the policy's variables.
    fn dist(&self, obs: &Tensor) -> Result<ActionDist>;

    /// The trainable variables, grouped. The default is a single empty group list,
    /// which only a fixed (non-trainable) policy should use.
    fn param_groups(&self) -> Vec<ParamGroup> {
        Vec::new()
    }

    /// The resource ledger of a policy whose circuit runs on a noisy device
    /// ([`crate::noise::ledger`]); `None` (the default) for every other policy.
    fn ledger(&self) -> Option<std::sync::Arc<crate::noise::ledger::Ledger>> {
        None
    }

    /// Total number of trainable scalars.
    fn num_params(&self) -> usize {
        self.param_groups().iter().map(ParamGroup::num_params).sum()
    }
}

/// `policy.dist(obs)` for acting or scoring, where nothing will be differentiated
/// (rollouts, evaluation episodes, the expert fit of a checkpoint): the circuit op keeps
/// no forward pass for a backward one ([`crate::quantum::op::inference`]). The values are
/// those of `dist`, bit for bit.
pub fn dist_for_inference(policy: &dyn Policy, obs: &Tensor) -> Result<ActionDist> {
    crate::quantum::op::inference(|| policy.dist(obs))
}

/// Run `f` with what `policy`'s noisy circuit spends counted as evaluation (nothing
/// changes for a policy without a ledger).
pub fn evaluating<T>(policy: &dyn Policy, f: impl FnOnce() -> T) -> T {
    match policy.ledger() {
        Some(l) => l.evaluating(f),
        None => f(),
    }
}
