//! Proximal policy optimisation (Schulman et al. 2017), CleanRL-style, in three reusable
//! pieces plus the classical training loop:
//!
//! 1. [`RolloutCollector::collect`] — sample `num_steps × num_envs` transitions with any
//!    [`Policy`] (MLP, QC or CQC), recording log π_old and V.
//! 2. [`gae`] — advantages Â_t (eq 16) and value targets R_t = Â_t + V(s_t).
//! 3. [`update`] — `num_epochs` passes over shuffled minibatches of the loss
//!    L = −J^CLIP (eq 11–12) + c_v·J^V (eq 17) − c_e·H[π], one backward per minibatch and
//!    one optimizer step per parameter group (each with its own learning rate and clipping).
//!
//! (Q)GAIL calls 1 → replaces the rewards with the discriminator's → 2 → 3 (issue 6).
//! [`train`] is the classical loop used for the CartPole and Acrobot experts.
//!
//! Conventions: the value loss is the plain mean squared error of eq 17 (as in SB3; CleanRL
//! has an extra ½); advantages are normalised per minibatch; the learning rate and the clip
//! range can be annealed linearly to 0 over the step budget (rl-baselines3-zoo's `lin_`).

use std::time::Instant;

use candle_core::{DType, Device, Tensor};
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

use super::critic::Critic;
use super::episodes::run_episodes;
use super::gae::gae;
use super::rollout::{Rollout, RolloutActions, RolloutCollector};
use super::RlError;
use crate::envs::{Env, EnvError, VecEnv};
use crate::nn::{Activation, AdamConfig, GroupOptimizer};
use crate::policy::mlp::{MlpPolicy, MlpPolicyConfig};
use crate::policy::Policy;
use crate::rng::{rng as seeded, stream, Rng};

/// The minibatch-update hyperparameters (the part of PPO that GAIL reuses).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UpdateConfig {
    /// Passes over the rollout per iteration ("epochs in one iteration").
    pub num_epochs: usize,
    /// Transitions per gradient step.
    pub minibatch_size: usize,
    /// ε of eq 12: the ratio is clipped to [1 − ε, 1 + ε].
    pub clip_coef: f64,
    /// Also clip the value prediction to V_old ± ε (CleanRL's `clip_vloss`).
    pub clip_vloss: bool,
    /// Weight c_e of the entropy bonus.
    pub ent_coef: f64,
    /// Weight c_v of the value loss (eq 17).
    pub vf_coef: f64,
    /// Normalise advantages to zero mean and unit variance per minibatch.
    pub norm_adv: bool,
    /// Stop the epochs of an iteration early once approx_kl exceeds this.
    pub target_kl: Option<f64>,
}

/// Everything PPO needs, one documented field per hyperparameter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PpoConfig {
    /// Environment copies stepped together.
    pub num_envs: usize,
    /// Steps per copy per iteration (the rollout is `num_envs × num_steps`).
    pub num_steps: usize,
    /// Environment-step budget.
    pub total_timesteps: u64,
    /// Adam learning rate (shared by the actor, log-std and value groups).
    pub learning_rate: f64,
    /// Anneal the learning rate linearly to 0 over the budget.
    pub anneal_lr: bool,
    /// Anneal the clip range ε linearly to 0 over the budget.
    pub anneal_clip: bool,
    /// Adam ε.
    pub adam_eps: f64,
    /// Discount γ.
    pub gamma: f64,
    /// GAE trace decay λ (the paper's ξ / τ in eq 16 and table D1).
    pub gae_lambda: f64,
    /// Per-group global gradient-norm bound (None: no clipping).
    pub max_grad_norm: Option<f64>,
    /// Minibatch update settings.
    pub update: UpdateConfig,
    /// Hidden widths of the policy network.
    pub policy_hidden: Vec<usize>,
    /// Hidden widths of the value network (eq 8).
    pub value_hidden: Vec<usize>,
    /// Activation of both networks.
    pub activation: Activation,
    /// Evaluate the deterministic policy every this many iterations (0: never).
    pub eval_every: usize,
    /// Episodes per evaluation.
    pub eval_episodes: usize,
    /// Stop training once an evaluation's mean return reaches this.
    pub target_return: Option<f64>,
}

impl PpoConfig {
    /// rl-baselines3-zoo's CartPole-v1 settings (8 envs × 32 steps, 20 epochs of one
    /// 256-minibatch, γ 0.98, λ 0.8, lr 1e-3 and clip 0.2 both annealed linearly), with
    /// a 64×64 tanh MLP, stopping once 50 deterministic evaluation episodes average 500.
    pub fn cartpole() -> Self {
        Self {
            num_envs: 8,
            num_steps: 32,
            total_timesteps: 100_000,
            learning_rate: 1e-3,
            anneal_lr: true,
            anneal_clip: true,
            adam_eps: 1e-5,
            gamma: 0.98,
            gae_lambda: 0.8,
            max_grad_norm: Some(0.5),
            update: UpdateConfig {
                num_epochs: 20,
                minibatch_size: 256,
                clip_coef: 0.2,
                clip_vloss: false,
                ent_coef: 0.0,
                vf_coef: 0.5,
                norm_adv: true,
                target_kl: None,
            },
            policy_hidden: vec![64, 64],
            value_hidden: vec![64, 64],
            activation: Activation::Tanh,
            eval_every: 10,
            eval_episodes: 50,
            target_return: Some(500.0),
        }
    }

    /// rl-baselines3-zoo's Acrobot-v1 settings (16 envs × 256 steps, 4 epochs, λ 0.94,
    /// γ 0.99, lr 3e-4) without observation normalisation, stopping once 50 deterministic
    /// evaluation episodes average −80.
    pub fn acrobot() -> Self {
        Self {
            num_envs: 16,
            num_steps: 256,
            total_timesteps: 1_000_000,
            learning_rate: 3e-4,
            anneal_lr: false,
            anneal_clip: false,
            adam_eps: 1e-5,
            gamma: 0.99,
            gae_lambda: 0.94,
            max_grad_norm: Some(0.5),
            update: UpdateConfig {
                num_epochs: 4,
                minibatch_size: 256,
                clip_coef: 0.2,
                clip_vloss: false,
                ent_coef: 0.0,
                vf_coef: 0.5,
                norm_adv: true,
                target_kl: None,
            },
            policy_hidden: vec![64, 64],
            value_hidden: vec![64, 64],
            activation: Activation::Tanh,
            eval_every: 5,
            eval_episodes: 50,
            target_return: Some(-80.0),
        }
    }

    /// The preset for a task id (CartPole's settings for unknown classic tasks).
    pub fn for_env(id: &str) -> Self {
        match id {
            "Acrobot-v1" => Self::acrobot(),
            _ => Self::cartpole(),
        }
    }

    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), RlError> {
        let pos = |f: &str, v: usize| {
            if v == 0 {
                Err(RlError::config(f, "must be at least 1"))
            } else {
                Ok(())
            }
        };
        pos("num_envs", self.num_envs)?;
        pos("num_steps", self.num_steps)?;
        pos("update.num_epochs", self.update.num_epochs)?;
        pos("update.minibatch_size", self.update.minibatch_size)?;
        pos("eval_episodes", self.eval_episodes)?;
        if self.total_timesteps < (self.num_envs * self.num_steps) as u64 {
            return Err(RlError::config(
                "total_timesteps",
                "must cover at least one rollout (num_envs × num_steps)",
            ));
        }
        let unit = |f: &str, v: f64| {
            if (0.0..=1.0).contains(&v) {
                Ok(())
            } else {
                Err(RlError::config(f, format!("must be in [0, 1], got {v}")))
            }
        };
        unit("gamma", self.gamma)?;
        unit("gae_lambda", self.gae_lambda)?;
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return Err(RlError::config(
                "learning_rate",
                format!("must be > 0, got {}", self.learning_rate),
            ));
        }
        if self.update.clip_coef <= 0.0 || self.update.clip_coef.is_nan() {
            return Err(RlError::config("update.clip_coef", "must be > 0"));
        }
        Ok(())
    }
}

/// A rollout flattened into training tensors' source data.
#[derive(Clone, Debug)]
pub struct Batch {
    pub obs_dim: usize,
    pub observations: Vec<f32>,
    pub actions: RolloutActions,
    pub log_probs: Vec<f32>,
    pub advantages: Vec<f32>,
    pub returns: Vec<f32>,
    pub values: Vec<f32>,
}

impl Batch {
    /// Run GAE (eq 16) on `rollout` (with whatever rewards it now holds).
    pub fn from_rollout(rollout: &Rollout, gamma: f64, gae_lambda: f64) -> Self {
        let (advantages, returns) = gae(
            &rollout.rewards,
            &rollout.values,
            &rollout.next_values,
            &rollout.dones(),
            rollout.num_envs,
            gamma,
            gae_lambda,
        );
        Self {
            obs_dim: rollout.obs_dim,
            observations: rollout.observations.clone(),
            actions: rollout.actions.clone(),
            log_probs: rollout.log_probs.clone(),
            advantages,
            returns,
            values: rollout.values.clone(),
        }
    }

    pub fn len(&self) -> usize {
        self.log_probs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.log_probs.is_empty()
    }

    /// 1 − Var[R − V] / Var[R] of the collection-time values (1 is perfect, ≤ 0 useless).
    pub fn explained_variance(&self) -> f64 {
        let var = |x: &mut dyn Iterator<Item = f64>| {
            let v: Vec<f64> = x.collect();
            let m = v.iter().sum::<f64>() / v.len().max(1) as f64;
            v.iter().map(|a| (a - m).powi(2)).sum::<f64>() / v.len().max(1) as f64
        };
        let var_r = var(&mut self.returns.iter().map(|&r| r as f64));
        if var_r == 0.0 {
            return f64::NAN;
        }
        let var_d = var(&mut self
            .returns
            .iter()
            .zip(&self.values)
            .map(|(r, v)| (r - v) as f64));
        1.0 - var_d / var_r
    }
}

/// What one call to [`update`] measured (means over its minibatches).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct UpdateStats {
    pub policy_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    /// Mean of (r − 1) − log r over the last epoch (Schulman's low-variance KL estimator).
    pub approx_kl: f64,
    /// Fraction of samples whose ratio left [1 − ε, 1 + ε].
    pub clip_fraction: f64,
    pub explained_variance: f64,
    /// Mean gradient norm (before clipping) per parameter group.
    pub grad_norms: Vec<(String, f64)>,
    pub minibatches: usize,
    /// Epochs run (fewer than `num_epochs` if `target_kl` stopped them).
    pub epochs: usize,
}

/// −J^CLIP of eq 12 from the probability ratio r (eq 11) and the advantages Â:
/// `−mean(min(r·Â, clip(r, 1 − ε, 1 + ε)·Â))`, ε = `clip_coef`.
pub fn clipped_surrogate_loss(
    ratio: &Tensor,
    advantages: &Tensor,
    clip_coef: f64,
) -> candle_core::Result<Tensor> {
    let surr1 = (ratio * advantages)?;
    let surr2 = (ratio.clamp(1.0 - clip_coef, 1.0 + clip_coef)? * advantages)?;
    surr1.minimum(&surr2)?.mean_all()?.neg()
}

/// The value loss of eq 17: `mean((V − R)²)`.
pub fn value_loss(values: &Tensor, returns: &Tensor) -> candle_core::Result<Tensor> {
    (values - returns)?.sqr()?.mean_all()
}

/// The PPO loss on one minibatch: `(total, policy_loss, value_loss, entropy, ratio)`.
///
/// policy_loss = −mean(min(r·Â, clip(r, 1−ε, 1+ε)·Â)) (eq 11–12), value_loss =
/// mean((V − R)²) (eq 17, optionally with the clipped-value variant), total =
/// policy_loss + c_v·value_loss − c_e·entropy.
#[allow(clippy::too_many_arguments)]
pub fn ppo_loss(
    policy: &dyn Policy,
    critic: &Critic,
    obs: &Tensor,
    actions: &Tensor,
    old_log_probs: &Tensor,
    advantages: &Tensor,
    returns: &Tensor,
    old_values: &Tensor,
    clip_coef: f64,
    cfg: &UpdateConfig,
) -> candle_core::Result<(Tensor, Tensor, Tensor, Tensor, Tensor)> {
    let dist = policy.dist(obs)?;
    let log_probs = dist.log_prob(actions)?.to_dtype(DType::F32)?;
    let ratio = (log_probs - old_log_probs)?.exp()?; // eq 11
    let policy_loss = clipped_surrogate_loss(&ratio, advantages, clip_coef)?;
    let values = critic.values(obs)?;
    let value_loss = if cfg.clip_vloss {
        let unclipped = (&values - returns)?.sqr()?;
        let clipped_v = (old_values + (&values - old_values)?.clamp(-clip_coef, clip_coef)?)?;
        let clipped = (clipped_v - returns)?.sqr()?;
        unclipped.maximum(&clipped)?.mean_all()?
    } else {
        value_loss(&values, returns)?
    };
    let entropy = dist.entropy()?.to_dtype(DType::F32)?.mean_all()?;
    let mut total = (&policy_loss + (&value_loss * cfg.vf_coef)?)?;
    if cfg.ent_coef != 0.0 {
        // Left out of the graph when its weight is 0, so backward skips it.
        total = (total - (&entropy * cfg.ent_coef)?)?;
    }
    Ok((total, policy_loss, value_loss, entropy, ratio))
}

/// `num_epochs` passes of shuffled minibatches over `batch`, one optimizer step (every
/// group of `optimizer`) per minibatch. `clip_coef` is the current ε (possibly annealed).
#[allow(clippy::too_many_arguments)]
pub fn update(
    policy: &dyn Policy,
    critic: &Critic,
    optimizer: &mut GroupOptimizer,
    batch: &Batch,
    cfg: &UpdateConfig,
    clip_coef: f64,
    rng: &mut Rng,
    device: &Device,
) -> Result<UpdateStats, RlError> {
    let n = batch.len();
    let mb = cfg.minibatch_size.min(n);
    let mut order: Vec<usize> = (0..n).collect();
    let mut stats = UpdateStats {
        explained_variance: batch.explained_variance(),
        ..Default::default()
    };
    let mut sums = [0f64; 3];
    let mut norm_sums: Vec<(String, f64)> = Vec::new();
    for epoch in 0..cfg.num_epochs {
        order.shuffle(rng);
        let (mut kl_sum, mut clip_sum, mut count) = (0f64, 0f64, 0usize);
        for chunk in order.chunks(mb) {
            let d = batch.obs_dim;
            let obs: Vec<f32> = chunk
                .iter()
                .flat_map(|&k| batch.observations[k * d..(k + 1) * d].iter().copied())
                .collect();
            let pick = |v: &[f32]| chunk.iter().map(|&k| v[k]).collect::<Vec<f32>>();
            let mut adv = pick(&batch.advantages);
            if cfg.norm_adv && adv.len() > 1 {
                let m = adv.iter().map(|&a| a as f64).sum::<f64>() / adv.len() as f64;
                let var = adv.iter().map(|&a| (a as f64 - m).powi(2)).sum::<f64>()
                    / (adv.len() - 1) as f64;
                let s = var.sqrt() + 1e-8;
                adv.iter_mut()
                    .for_each(|a| *a = ((*a as f64 - m) / s) as f32);
            }
            let b = chunk.len();
            let obs = Tensor::from_vec(obs, (b, d), device)?;
            let actions = batch.actions.select(chunk).to_tensor(device)?;
            let old_lp = Tensor::from_vec(pick(&batch.log_probs), b, device)?;
            let adv = Tensor::from_vec(adv, b, device)?;
            let ret = Tensor::from_vec(pick(&batch.returns), b, device)?;
            let old_v = Tensor::from_vec(pick(&batch.values), b, device)?;
            let (loss, pl, vl, ent, ratio) = ppo_loss(
                policy, critic, &obs, &actions, &old_lp, &adv, &ret, &old_v, clip_coef, cfg,
            )?;
            let group_stats = optimizer.backward_step(&loss)?;
            let scalars = Tensor::stack(&[pl, vl, ent], 0)?.to_vec1::<f32>()?;
            for (s, x) in sums.iter_mut().zip(&scalars) {
                *s += *x as f64;
            }
            if !scalars.iter().all(|x| x.is_finite()) {
                return Err(RlError::NonFinite {
                    what: "PPO loss".into(),
                    iteration: epoch,
                });
            }
            for r in ratio.to_vec1::<f32>()? {
                let r = r as f64;
                kl_sum += (r - 1.0) - r.ln();
                clip_sum += ((r - 1.0).abs() > clip_coef) as u8 as f64;
            }
            count += b;
            if norm_sums.is_empty() {
                norm_sums = group_stats.iter().map(|g| (g.name.clone(), 0.0)).collect();
            }
            for (acc, g) in norm_sums.iter_mut().zip(&group_stats) {
                acc.1 += g.grad_norm;
            }
            stats.minibatches += 1;
        }
        stats.epochs = epoch + 1;
        stats.approx_kl = kl_sum / count.max(1) as f64;
        stats.clip_fraction = clip_sum / count.max(1) as f64;
        if cfg.target_kl.is_some_and(|t| stats.approx_kl > t) {
            break;
        }
    }
    let m = stats.minibatches.max(1) as f64;
    stats.policy_loss = sums[0] / m;
    stats.value_loss = sums[1] / m;
    stats.entropy = sums[2] / m;
    stats.grad_norms = norm_sums.into_iter().map(|(k, v)| (k, v / m)).collect();
    Ok(stats)
}

/// One logged iteration of [`train`].
#[derive(Clone, Debug, Serialize)]
pub struct IterationLog {
    pub iteration: usize,
    pub env_steps: u64,
    pub wall_seconds: f64,
    /// Environment steps per second since the start.
    pub sps: f64,
    /// Mean return of the episodes that finished during this iteration's rollout (NaN if none).
    pub episodic_return: f64,
    pub episodes: usize,
    pub learning_rate: f64,
    pub clip_coef: f64,
    /// Mean deterministic evaluation return, on evaluation iterations.
    pub eval_return: Option<f64>,
    pub stats: UpdateStats,
}

/// A trained PPO agent and how it got there.
pub struct PpoOutcome {
    pub policy: MlpPolicy,
    pub critic: Critic,
    pub log: Vec<IterationLog>,
    pub env_steps: u64,
    pub wall_seconds: f64,
    /// `(env_steps, wall_seconds)` when an evaluation first reached `target_return`.
    pub reached_target: Option<(u64, f64)>,
}

/// Train an MLP policy with PPO on `num_envs` copies made by `make_env`.
/// `on_iteration` sees every log line (progress bars, CSV).
pub fn train(
    make_env: &dyn Fn() -> Result<Box<dyn Env>, EnvError>,
    cfg: &PpoConfig,
    seed: u64,
    device: &Device,
    on_iteration: &mut dyn FnMut(&IterationLog),
) -> Result<PpoOutcome, RlError> {
    cfg.validate()?;
    let start = Instant::now();
    let venv = VecEnv::new(
        (0..cfg.num_envs)
            .map(|_| make_env())
            .collect::<Result<_, _>>()?,
    )?;
    let obs_dim = venv.obs_dim();
    let action_space = venv.action_space();
    let mut init_rng = seeded(seed);
    let pcfg = MlpPolicyConfig {
        hidden: cfg.policy_hidden.clone(),
        activation: cfg.activation,
        init_log_std: 0.0,
    };
    let policy = MlpPolicy::new(obs_dim, &action_space, &pcfg, &mut init_rng, device)?;
    let critic = Critic::new(
        obs_dim,
        &cfg.value_hidden,
        cfg.activation,
        &mut init_rng,
        device,
    )?;
    let adam = AdamConfig::new(cfg.learning_rate)
        .with_eps(cfg.adam_eps)
        .with_max_grad_norm(cfg.max_grad_norm);
    let mut groups: Vec<_> = policy
        .param_groups()
        .into_iter()
        .map(|g| (g, adam.clone()))
        .collect();
    groups.push((critic.param_group(), adam));
    let mut optimizer = GroupOptimizer::new(groups)?;
    let lr0 = optimizer.learning_rates();
    let mut collector = RolloutCollector::new(venv, seed, device)?;
    let mut update_rng = stream(seed, 2 << 32);
    let batch_size = (cfg.num_envs * cfg.num_steps) as u64;
    let iterations = (cfg.total_timesteps / batch_size) as usize;
    let mut log = Vec::with_capacity(iterations);
    let mut reached_target = None;
    for iteration in 1..=iterations {
        let frac = 1.0 - (iteration - 1) as f64 / iterations as f64;
        if cfg.anneal_lr {
            optimizer.set_lr_fraction(&lr0, frac);
        }
        let clip_coef = if cfg.anneal_clip {
            cfg.update.clip_coef * frac
        } else {
            cfg.update.clip_coef
        };
        let rollout = collector.collect(&policy, &critic, cfg.num_steps)?;
        let batch = Batch::from_rollout(&rollout, cfg.gamma, cfg.gae_lambda);
        let stats = update(
            &policy,
            &critic,
            &mut optimizer,
            &batch,
            &cfg.update,
            clip_coef,
            &mut update_rng,
            device,
        )?;
        let episodes = rollout.episodes.len();
        let episodic_return = if episodes > 0 {
            rollout
                .episodes
                .iter()
                .map(|e| e.episode_return)
                .sum::<f64>()
                / episodes as f64
        } else {
            f64::NAN
        };
        let eval_return =
            if cfg.eval_every > 0 && (iteration % cfg.eval_every == 0 || iteration == iterations) {
                let eps = run_episodes(
                    make_env,
                    &policy,
                    cfg.eval_episodes,
                    cfg.eval_episodes,
                    seed ^ 0xE7A1,
                    true,
                    false,
                    device,
                )?;
                Some(eps.iter().map(|e| e.total_reward()).sum::<f64>() / eps.len() as f64)
            } else {
                None
            };
        let wall_seconds = start.elapsed().as_secs_f64();
        let entry = IterationLog {
            iteration,
            env_steps: collector.env_steps(),
            wall_seconds,
            sps: collector.env_steps() as f64 / wall_seconds.max(1e-9),
            episodic_return,
            episodes,
            learning_rate: optimizer.learning_rates()[0],
            clip_coef,
            eval_return,
            stats,
        };
        on_iteration(&entry);
        log.push(entry);
        if let (Some(target), Some(ret)) = (cfg.target_return, eval_return) {
            if ret >= target {
                reached_target = Some((collector.env_steps(), wall_seconds));
                break;
            }
        }
    }
    Ok(PpoOutcome {
        policy,
        critic,
        log,
        env_steps: collector.env_steps(),
        wall_seconds: start.elapsed().as_secs_f64(),
        reached_target,
    })
}
