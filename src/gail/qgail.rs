//! Algorithm 1 (QGAIL; classical GAIL with an MLP policy), read top to bottom:
//!
//! ```text
//! for i = 0, 1, 2, …
//!   2: sample trajectories with π_θi                      → Gail::collect
//!   3: update D by eq 22 on policy vs expert pairs         → Gail::update_discriminator
//!      relabel every step with e_t (eq 16 or a variant)    → Gail::expert_rewards
//!      advantages by truncated GAE (eq 16)                 → Gail::advantages
//!   4: PPO step on θ, clipped surrogate (eq 11–12, 23)     → Gail::ppo_update
//!   5: value step on w_v, squared error (eq 17, 24)        → Gail::ppo_update
//! ```
//!
//! The environment's own reward is never used for training: it is only recorded as the
//! "true return" of finished episodes and of evaluations.
//!
//! **Variable-length episodes.** With e_t = −log D > 0 every extra step pays, so the policy
//! is rewarded for *surviving*; with e_t = log(1−D) < 0 it is rewarded for *ending*
//! episodes. The first is harmless in CartPole (the expert survives too) and harmful in
//! MountainCar and Acrobot, where the expert ends the episode as soon as it can. Two
//! remedies are offered: the signed reward `logit` (log(1−D) − log D), and absorbing states
//! (`disc.absorbing`): after a true termination (not a time-limit truncation) D sees an
//! absorbing pair, and GAE bootstraps the terminal step with V_abs = e_abs / (1 − γ), the value
//! of staying in the absorbing state forever, so ending an episode is worth exactly what D
//! thinks the expert's endings are worth.

use std::collections::BTreeMap;

use candle_core::{DType, Device, Result, Tensor};
use rand::seq::SliceRandom;

use super::bc::{self, BcStats};
use super::config::GailConfig;
use super::discriminator::{DiscStats, Discriminator, Pairs};
use super::nets;
use super::policies::{build_policy, group_optimizers};
use crate::envs::{Action, Space, VecEnv};
use crate::nn::{Checkpoint, GroupOptimizer, Mlp};
use crate::policy::{ParamGroup, Policy};
use crate::rl::ppo::{clipped_surrogate_loss, value_loss};
use crate::rng::{stream, Rng};

/// One rollout of `steps_per_iter` environment steps (time-major: index `t * N + i`).
pub struct Batch {
    pub num_envs: usize,
    pub obs: Vec<f32>,
    pub actions: Vec<Action>,
    pub logp: Vec<f32>,
    pub values: Vec<f32>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    /// V(final observation) for truncated steps (bootstrap), 0 elsewhere.
    pub final_values: Vec<f32>,
    /// V(s_T) of the observation after the last step of each copy.
    pub last_values: Vec<f32>,
    /// The policy's (s, a) pairs for D, plus one absorbing pair per termination if enabled.
    pub pairs: Pairs,
    /// True returns and final QFIs (sensor) of episodes that ended during the rollout.
    pub episode_returns: Vec<f64>,
    pub episode_qfis: Vec<f64>,
}

/// What one PPO update reports.
#[derive(Clone, Debug, Default)]
pub struct PpoStats {
    pub policy_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    pub approx_kl: f64,
    pub clip_fraction: f64,
    /// Mean gradient norm (before clipping) of each group over the update's minibatches.
    pub grad_norms: BTreeMap<String, f64>,
}

/// Everything Algorithm 1 trains, plus the environments it samples from.
pub struct Gail {
    pub cfg: GailConfig,
    pub dev: Device,
    envs: VecEnv,
    obs_dim: usize,
    pub action_space: Space,
    obs: Vec<f64>,
    pub policy: Box<dyn Policy>,
    pub value: Mlp,
    /// One Adam per policy group, then `value`.
    opt: GroupOptimizer,
    pub disc: Discriminator,
    expert: Pairs,
    pub rng: Rng,
    pub iteration: usize,
    pub env_steps: u64,
    /// Initial learning rates of the policy groups and the value network (for annealing).
    base_lrs: Vec<f64>,
}

/// Rows of `obs` (f64, row-major) as an f32 tensor `[rows, dim]`.
pub fn obs_tensor(obs: &[f64], dim: usize, dev: &Device) -> Result<Tensor> {
    let v: Vec<f32> = obs.iter().map(|&x| x as f32).collect();
    Tensor::from_vec(v, (obs.len() / dim, dim), dev)
}

/// Actions as the tensor [`crate::policy::ActionDist::log_prob`] expects.
pub fn actions_tensor(actions: &[Action], space: &Space, dev: &Device) -> Result<Tensor> {
    match space {
        Space::Discrete { .. } => {
            let a: Vec<u32> = actions
                .iter()
                .map(|a| {
                    if let Action::Discrete(i) = a {
                        *i as u32
                    } else {
                        0
                    }
                })
                .collect();
            Tensor::from_vec(a, actions.len(), dev)
        }
        Space::Box { low, .. } => {
            let d = low.len();
            let mut v = Vec::with_capacity(actions.len() * d);
            for a in actions {
                match a {
                    Action::Continuous(x) => v.extend(x.iter().map(|&x| x as f32)),
                    Action::Discrete(i) => v.push(*i as f32),
                }
            }
            Tensor::from_vec(v, (actions.len(), d), dev)
        }
    }
}

fn scalar(t: &Tensor) -> Result<f64> {
    t.to_dtype(DType::F64)?.to_scalar::<f64>()
}

impl Gail {
    /// Build policy, value network and discriminator for `cfg` (seeded by `cfg.seed`) over
    /// `envs`, imitating `expert`.
    pub fn new(cfg: GailConfig, envs: VecEnv, expert: Pairs) -> anyhow::Result<Self> {
        let dev = Device::Cpu;
        let obs_dim = envs.obs_dim();
        let action_space = envs.action_space();
        if expert.obs_dim != obs_dim || expert.act_dim != action_space.dim() {
            anyhow::bail!(
                "expert pairs have observation/action dims {}/{}, {} has {}/{}",
                expert.obs_dim,
                expert.act_dim,
                envs.id(),
                obs_dim,
                action_space.dim()
            );
        }
        // Separate, fixed streams for initialisation so changing one network's size does not
        // reshuffle the others.
        let mut policy_rng = stream(cfg.seed, 1001);
        let policy = build_policy(&cfg, obs_dim, &action_space, &mut policy_rng, &dev)?;
        let mut groups = group_optimizers(&cfg, policy.as_ref(), 1.0);
        let act = nets::activation("value.activation", &cfg.value.activation)?;
        let mut value_rng = stream(cfg.seed, 1002);
        let value = nets::mlp(
            obs_dim,
            &cfg.value.hidden,
            1,
            act,
            1.0,
            &mut value_rng,
            &dev,
        )?;
        groups.push((
            ParamGroup::new("value", value.vars()),
            nets::adam(cfg.value.lr, 0.0, cfg.value.max_grad_norm, 0.0),
        ));
        let opt = GroupOptimizer::new(groups)?;
        let disc = Discriminator::new(&cfg.disc, &expert, &mut stream(cfg.seed, 1003), &dev)?;
        let mut envs = envs;
        let obs = envs.reset(cfg.seed)?;
        let rng = stream(cfg.seed, 1004);
        let base_lrs = opt.learning_rates();
        Ok(Self {
            cfg,
            dev,
            envs,
            obs_dim,
            action_space,
            obs,
            policy,
            value,
            opt,
            disc,
            expert,
            rng,
            iteration: 0,
            env_steps: 0,
            base_lrs,
        })
    }

    /// Scalar parameters per group: the policy's groups, `value` and `disc`.
    pub fn param_counts(&self) -> BTreeMap<String, usize> {
        let mut m: BTreeMap<String, usize> = self
            .policy
            .param_groups()
            .iter()
            .map(|g| (g.name.clone(), g.num_params()))
            .collect();
        m.insert("value".into(), self.value.num_params());
        m.insert("disc".into(), self.disc.net().num_params());
        m
    }

    /// Names of the groups whose gradient norms are logged (policy groups, value, disc).
    pub fn group_names(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .opt
            .groups()
            .iter()
            .map(|o| o.name().to_string())
            .collect();
        v.push("disc".into());
        v
    }

    fn values_of(&self, obs: &[f64]) -> Result<Vec<f32>> {
        self.value
            .forward(&obs_tensor(obs, self.obs_dim, &self.dev)?)?
            .squeeze(1)?
            .to_vec1::<f32>()
    }

    /// Scale the policy's and value network's learning rates to `frac` × their initial values.
    pub fn set_lr_fraction(&mut self, frac: f64) {
        self.opt.set_lr_fraction(&self.base_lrs, frac);
    }

    /// Line 2: sample `steps_per_iter` steps with the current policy.
    pub fn collect(&mut self) -> anyhow::Result<Batch> {
        let n = self.envs.num_envs();
        let steps = self.cfg.steps_per_iter / n;
        let total = steps * n;
        let mut b = Batch {
            num_envs: n,
            obs: Vec::with_capacity(total * self.obs_dim),
            actions: Vec::with_capacity(total),
            logp: Vec::with_capacity(total),
            values: Vec::with_capacity(total),
            terminated: Vec::with_capacity(total),
            truncated: Vec::with_capacity(total),
            final_values: vec![0.0; total],
            last_values: Vec::new(),
            pairs: Pairs::new(self.obs_dim, self.action_space.dim()),
            episode_returns: Vec::new(),
            episode_qfis: Vec::new(),
        };
        for t in 0..steps {
            let obs_t = obs_tensor(&self.obs, self.obs_dim, &self.dev)?;
            let dist = self.policy.dist(&obs_t)?;
            let actions = dist.sample(&mut self.rng)?;
            let logp = dist.log_prob(&actions_tensor(&actions, &self.action_space, &self.dev)?)?;
            b.logp.extend(logp.to_vec1::<f32>()?);
            b.values
                .extend(self.value.forward(&obs_t)?.squeeze(1)?.to_vec1::<f32>()?);
            let step = self.envs.step(&actions)?;
            for (i, a) in actions.iter().enumerate() {
                let o = &self.obs[i * self.obs_dim..(i + 1) * self.obs_dim];
                b.obs.extend(o.iter().map(|&x| x as f32));
                b.pairs.push(o, a, &self.action_space);
                if step.terminated[i] && self.cfg.disc.absorbing {
                    b.pairs.push_absorbing();
                }
                if step.done(i) {
                    if let Some(q) = step.infos[i].qfi {
                        b.episode_qfis.push(q);
                    }
                }
            }
            // Bootstrap values of truncated episodes from their final observations.
            let trunc: Vec<usize> = (0..n)
                .filter(|&i| step.truncated[i] && !step.terminated[i])
                .collect();
            if !trunc.is_empty() {
                let fin: Vec<f64> = trunc
                    .iter()
                    .flat_map(|&i| step.final_observations[i].clone().unwrap_or_default())
                    .collect();
                for (k, v) in trunc.iter().zip(self.values_of(&fin)?) {
                    b.final_values[t * n + k] = v;
                }
            }
            b.terminated.extend(&step.terminated);
            b.truncated.extend(&step.truncated);
            b.episode_returns
                .extend(step.episodes.iter().map(|e| e.episode_return));
            b.actions.extend(actions);
            self.obs = step.observations;
        }
        b.last_values = self.values_of(&self.obs)?;
        self.env_steps += total as u64;
        Ok(b)
    }

    /// Line 3: update D on the batch's pairs against the expert's (eq 22).
    pub fn update_discriminator(&mut self, batch: &Batch) -> Result<DiscStats> {
        self.disc.update(&batch.pairs, &self.expert, &mut self.rng)
    }

    /// e_t for every step of the batch (eq 16 or the configured variant), and the absorbing
    /// state's reward if absorbing states are on.
    pub fn expert_rewards(&self, batch: &Batch) -> Result<(Vec<f32>, Option<f32>)> {
        let all = self.disc.reward(&batch.pairs)?;
        // Drop the absorbing pairs: they are not steps of the rollout.
        let rewards: Vec<f32> = all
            .iter()
            .zip(&batch.pairs.absorbing)
            .filter(|(_, &f)| f < 0.5)
            .map(|(&r, _)| r)
            .collect();
        let abs = if self.cfg.disc.absorbing {
            Some(self.disc.absorbing_reward()?)
        } else {
            None
        };
        Ok((rewards, abs))
    }

    /// Truncated GAE (eq 16) over the time-major batch; returns (advantages, returns).
    pub fn advantages(
        &self,
        batch: &Batch,
        rewards: &[f32],
        absorbing_reward: Option<f32>,
    ) -> (Vec<f32>, Vec<f32>) {
        let (gamma, lam) = (self.cfg.ppo.gamma as f32, self.cfg.ppo.gae_lambda as f32);
        let v_abs = absorbing_reward.map(|r| r / (1.0 - gamma)).unwrap_or(0.0);
        gae(
            rewards,
            &batch.values,
            &batch.terminated,
            &batch.truncated,
            &batch.final_values,
            &batch.last_values,
            batch.num_envs,
            gamma,
            lam,
            v_abs,
        )
    }

    /// Lines 4–5: `epochs` passes of minibatch Adam steps on the clipped surrogate (each
    /// policy group with its own optimizer) and on the value error. With `train_policy`
    /// false only the value step is taken (`bc.hold_iterations`).
    pub fn ppo_update(
        &mut self,
        batch: &Batch,
        adv: &[f32],
        returns: &[f32],
        train_policy: bool,
    ) -> Result<PpoStats> {
        let cfg = self.cfg.ppo.clone();
        let total = adv.len();
        let obs_all = Tensor::from_vec(batch.obs.clone(), (total, self.obs_dim), &self.dev)?;
        let act_all = actions_tensor(&batch.actions, &self.action_space, &self.dev)?;
        let logp_all = Tensor::from_vec(batch.logp.clone(), total, &self.dev)?;
        let adv_all = Tensor::from_vec(adv.to_vec(), total, &self.dev)?;
        let ret_all = Tensor::from_vec(returns.to_vec(), total, &self.dev)?;
        let mut idx: Vec<u32> = (0..total as u32).collect();
        let mut stats = PpoStats::default();
        let (mut steps, mut kl_sum, mut cf_sum) = (0usize, 0.0, 0.0);
        let mut norm_sums: BTreeMap<String, f64> = BTreeMap::new();
        'epochs: for _ in 0..cfg.epochs {
            idx.shuffle(&mut self.rng);
            let mut epoch_kl = 0.0;
            let mut epoch_mb = 0usize;
            for mb in idx.chunks(cfg.minibatch_size) {
                let mb_idx = Tensor::from_slice(mb, mb.len(), &self.dev)?;
                let obs = obs_all.index_select(&mb_idx, 0)?;
                let act = act_all.index_select(&mb_idx, 0)?;
                let old_logp = logp_all.index_select(&mb_idx, 0)?;
                let mut a = adv_all.index_select(&mb_idx, 0)?;
                if cfg.norm_adv && mb.len() > 1 {
                    let mean = a.mean_all()?;
                    let std = a.broadcast_sub(&mean)?.sqr()?.mean_all()?.sqrt()?;
                    a = a.broadcast_sub(&mean)?.broadcast_div(&(std + 1e-8)?)?;
                }
                // Eq 11–12: ratio and clipped surrogate.
                let dist = self.policy.dist(&obs)?;
                let logp = dist.log_prob(&act)?;
                let log_ratio = (&logp - &old_logp)?;
                let ratio = log_ratio.exp()?;
                let eps = cfg.clip_coef;
                let policy_loss = clipped_surrogate_loss(&ratio, &a, eps)?;
                let entropy = dist.entropy()?.mean_all()?;
                // Eq 17: squared error of V against the GAE returns, halved (CleanRL).
                let v = self.value.forward(&obs)?.squeeze(1)?;
                let value_loss = (value_loss(&v, &ret_all.index_select(&mb_idx, 0)?)? * 0.5)?;
                let loss = if train_policy {
                    ((&policy_loss - (&entropy * cfg.ent_coef)?)? + &value_loss)?
                } else {
                    value_loss.clone()
                };
                let grads = loss.backward()?;
                for g in self.opt.step(&grads)? {
                    *norm_sums.entry(g.name).or_default() += g.grad_norm;
                }
                // Diagnostics (CleanRL's estimators).
                let lr = log_ratio.detach();
                let kl = scalar(&((lr.exp()? - 1.0)? - &lr)?.mean_all()?)?;
                let cf = scalar(
                    &((ratio.detach() - 1.0)?
                        .abs()?
                        .gt(eps)?
                        .to_dtype(DType::F32)?
                        .mean_all()?),
                )?;
                stats.policy_loss = scalar(&policy_loss)?;
                stats.value_loss = scalar(&value_loss)?;
                stats.entropy = scalar(&entropy)?;
                kl_sum += kl;
                cf_sum += cf;
                epoch_kl += kl;
                epoch_mb += 1;
                steps += 1;
            }
            if cfg.target_kl > 0.0 && epoch_kl / epoch_mb.max(1) as f64 > cfg.target_kl {
                break 'epochs;
            }
        }
        let s = steps.max(1) as f64;
        stats.approx_kl = kl_sum / s;
        stats.clip_fraction = cf_sum / s;
        stats.grad_norms = norm_sums.into_iter().map(|(k, v)| (k, v / s)).collect();
        Ok(stats)
    }

    /// Named tensors of every network and optimizer, for a checkpoint.
    pub fn checkpoint_tensors(&self) -> Result<Vec<(String, Tensor)>> {
        let mut out = Vec::new();
        for g in self.policy.param_groups() {
            for (i, v) in g.vars.iter().enumerate() {
                out.push((format!("policy.{}.{i}", g.name), v.as_tensor().clone()));
            }
        }
        for net in [
            self.value.named_vars("value."),
            self.disc.net().named_vars("disc."),
        ] {
            out.extend(net.into_iter().map(|(k, v)| (k, v.as_tensor().clone())));
        }
        let (mean, std) = self.disc.obs_stats();
        out.push(("disc.obs_mean".into(), Tensor::new(mean, &self.dev)?));
        out.push(("disc.obs_std".into(), Tensor::new(std, &self.dev)?));
        out.extend(self.opt.state_tensors("opt.")?);
        out.extend(self.disc.opt.state_tensors("opt.disc.")?);
        Ok(out)
    }

    /// Restore what [`Gail::checkpoint_tensors`] saved.
    pub fn restore(&mut self, ckpt: &Checkpoint) -> anyhow::Result<()> {
        let get = |k: &str| ckpt.get(k).cloned();
        load_policy(self.policy.as_ref(), &get)?;
        ckpt.restore(&self.value.named_vars("value."))?;
        ckpt.restore(&self.disc.net().named_vars("disc."))?;
        if let (Some(m), Some(s)) = (get("disc.obs_mean"), get("disc.obs_std")) {
            self.disc
                .set_obs_stats(m.to_vec1::<f32>()?, s.to_vec1::<f32>()?);
        }
        self.opt.load_state("opt.", &get)?;
        self.disc.opt.load_state("opt.disc.", &get)?;
        Ok(())
    }

    /// The behaviour-cloning warm start ([`bc`]) on the expert pairs, from its own seed
    /// stream.
    pub fn behaviour_clone(&mut self) -> anyhow::Result<BcStats> {
        let mut rng = stream(self.cfg.seed, 1005);
        bc::pretrain(
            self.policy.as_ref(),
            &self.cfg,
            &self.expert,
            &self.action_space,
            &mut rng,
            &self.dev,
        )
    }

    /// Restart the environments from a fresh seed (used after a resume, since episodes in
    /// progress are not part of a checkpoint).
    pub fn reset_envs(&mut self, seed: u64) -> anyhow::Result<()> {
        self.obs = self.envs.reset(seed)?;
        Ok(())
    }
}

/// Set a policy's variables from `policy.<group>.<i>` tensors.
pub fn load_policy(policy: &dyn Policy, get: &dyn Fn(&str) -> Option<Tensor>) -> Result<()> {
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

/// Truncated GAE (eq 16) for a time-major batch of `n` copies.
///
/// At a terminated step the next value is `v_abs` (0 without absorbing states) and the
/// recursion restarts; at a truncated step it is V(final observation) and the recursion
/// restarts; otherwise it is V(s_{t+1}).
#[allow(clippy::too_many_arguments)]
pub fn gae(
    rewards: &[f32],
    values: &[f32],
    terminated: &[bool],
    truncated: &[bool],
    final_values: &[f32],
    last_values: &[f32],
    n: usize,
    gamma: f32,
    lam: f32,
    v_abs: f32,
) -> (Vec<f32>, Vec<f32>) {
    let total = rewards.len();
    let steps = total / n;
    let mut adv = vec![0f32; total];
    let mut carry = vec![0f32; n];
    for t in (0..steps).rev() {
        for i in 0..n {
            let k = t * n + i;
            let next_v = if t + 1 == steps {
                last_values[i]
            } else {
                values[k + n]
            };
            let (next_v, cont) = if terminated[k] {
                (v_abs, 0.0)
            } else if truncated[k] {
                (final_values[k], 0.0)
            } else {
                (next_v, 1.0)
            };
            let delta = rewards[k] + gamma * next_v - values[k];
            carry[i] = delta + gamma * lam * cont * carry[i];
            adv[k] = carry[i];
        }
    }
    let ret = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, ret)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gae_matches_hand_computation() {
        // One copy, three steps, termination at t = 1, then one more step.
        // γ = 0.5, λ = 0.5. values (1, 2, 3), last value 4, rewards (1, 1, 1).
        let (adv, ret) = gae(
            &[1.0, 1.0, 1.0],
            &[1.0, 2.0, 3.0],
            &[false, true, false],
            &[false, false, false],
            &[0.0; 3],
            &[4.0],
            1,
            0.5,
            0.5,
            0.0,
        );
        // t=2: δ = 1 + 0.5·4 − 3 = 0 → A = 0.
        // t=1: terminated: δ = 1 + 0 − 2 = −1 → A = −1.
        // t=0: δ = 1 + 0.5·2 − 1 = 1, A = 1 + 0.25·(−1) = 0.75.
        assert_eq!(adv, vec![0.75, -1.0, 0.0]);
        assert_eq!(ret, vec![1.75, 1.0, 3.0]);
        // Absorbing value replaces the 0 at the terminal step; truncation bootstraps.
        let (adv, _) = gae(
            &[1.0, 1.0],
            &[0.0, 0.0],
            &[true, false],
            &[false, true],
            &[0.0, 10.0],
            &[0.0],
            1,
            0.5,
            1.0,
            2.0,
        );
        assert_eq!(adv, vec![2.0, 6.0]);
    }
}
