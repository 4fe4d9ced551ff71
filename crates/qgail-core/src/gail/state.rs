//! A run's checkpoint: every network's weights, every optimizer's moments, D's input
//! normalisation, and the [`ResumeState`] (environments mid-episode, every RNG stream), so a
//! run killed at any iteration and resumed continues exactly the same run.

use candle_core::{Result as CResult, Tensor};
use serde::{Deserialize, Serialize};

use super::algorithm::Gail;
use crate::nn::Checkpoint;
use crate::policy::Policy;
use crate::rl::ppo::CollectorSnapshot;
use crate::rng::RngState;

/// What, besides tensors, the next iteration depends on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResumeState {
    pub iteration: usize,
    pub collector: CollectorSnapshot,
    pub disc_rng: RngState,
    pub update_rng: RngState,
    /// A noisy policy's ledger: executions and shots so far and its call counter, the
    /// index of the next call's seed ([`crate::noise::ledger`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quantum: Option<crate::noise::ledger::Spent>,
}

impl Gail {
    /// Named tensors of every network and optimizer, for a checkpoint.
    pub fn checkpoint_tensors(&self) -> CResult<Vec<(String, Tensor)>> {
        let mut out = Vec::new();
        for g in self.policy.param_groups() {
            for (i, v) in g.vars.iter().enumerate() {
                out.push((format!("policy.{}.{i}", g.name), v.as_tensor().clone()));
            }
        }
        for net in [
            self.critic.named_vars(),
            self.disc.net().named_vars("disc."),
        ] {
            out.extend(net.into_iter().map(|(k, v)| (k, v.as_tensor().clone())));
        }
        let dev = candle_core::Device::Cpu;
        let (mean, std) = self.disc.obs_stats();
        out.push(("disc.obs_mean".into(), Tensor::new(mean, &dev)?));
        out.push(("disc.obs_std".into(), Tensor::new(std, &dev)?));
        out.extend(self.optimizer.state_tensors("opt.")?);
        out.extend(self.disc.opt.state_tensors("opt.disc.")?);
        Ok(out)
    }

    /// The non-tensor state of the run.
    pub fn resume_state(&self) -> anyhow::Result<ResumeState> {
        Ok(ResumeState {
            iteration: self.iteration,
            collector: self.collector.snapshot()?,
            disc_rng: RngState::of(&self.disc_rng),
            update_rng: RngState::of(&self.update_rng),
            quantum: self.policy.ledger().map(|l| l.spent()),
        })
    }

    /// Set the policy, value network and discriminator (weights and input normalisation)
    /// from another run's checkpoint, leaving the optimizers and RNG streams fresh: the
    /// start of a fine-tuning run ([`super::finetune`]).
    pub fn load_weights(&mut self, ckpt: &Checkpoint) -> anyhow::Result<()> {
        let get = |k: &str| ckpt.get(k).cloned();
        load_policy(self.policy.as_ref(), &get)?;
        ckpt.restore(&self.critic.named_vars())?;
        ckpt.restore(&self.disc.net().named_vars("disc."))?;
        if let (Some(m), Some(s)) = (get("disc.obs_mean"), get("disc.obs_std")) {
            self.disc
                .set_obs_stats(m.to_vec1::<f32>()?, s.to_vec1::<f32>()?);
        }
        Ok(())
    }

    /// Restore what [`Gail::checkpoint_tensors`] and [`Gail::resume_state`] saved.
    pub fn restore(&mut self, ckpt: &Checkpoint, state: &ResumeState) -> anyhow::Result<()> {
        let get = |k: &str| ckpt.get(k).cloned();
        load_policy(self.policy.as_ref(), &get)?;
        ckpt.restore(&self.critic.named_vars())?;
        ckpt.restore(&self.disc.net().named_vars("disc."))?;
        if let (Some(m), Some(s)) = (get("disc.obs_mean"), get("disc.obs_std")) {
            self.disc
                .set_obs_stats(m.to_vec1::<f32>()?, s.to_vec1::<f32>()?);
        }
        self.optimizer.load_state("opt.", &get)?;
        self.disc.opt.load_state("opt.disc.", &get)?;
        self.collector.restore(&state.collector)?;
        let rng = |r: &RngState| r.to_rng().map_err(anyhow::Error::msg);
        self.disc_rng = rng(&state.disc_rng)?;
        self.update_rng = rng(&state.update_rng)?;
        self.iteration = state.iteration;
        if let (Some(l), Some(s)) = (self.policy.ledger(), &state.quantum) {
            l.restore(s);
        }
        Ok(())
    }
}

/// Set a policy's variables from `policy.<group>.<i>` tensors.
pub fn load_policy(policy: &dyn Policy, get: &dyn Fn(&str) -> Option<Tensor>) -> CResult<()> {
    for g in policy.param_groups() {
        for (i, v) in g.vars.iter().enumerate() {
            let key = format!("policy.{}.{i}", g.name);
            let t = get(&key)
                .ok_or_else(|| candle_core::Error::Msg(format!("checkpoint lacks `{key}`")))?;
            if t.dims() != v.dims() {
                candle_core::bail!(
                    "checkpoint tensor `{key}` has shape {:?}, the policy needs {:?}",
                    t.dims(),
                    v.dims()
                );
            }
            v.set(&t.to_dtype(v.dtype())?)?;
        }
    }
    Ok(())
}
