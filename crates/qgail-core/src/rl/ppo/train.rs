//! The classical PPO loop (the CartPole-v1 and Acrobot-v1 experts), CleanRL's `ppo.py` read
//! top to bottom: collect → GAE → update → evaluate, on the pieces of [`super`].

use std::time::Instant;

use candle_core::Device;
use serde::{Deserialize, Serialize};

use super::{update, Batch, Learner, PpoConfig, RolloutCollector, UpdateStats};
use crate::envs::{Env, EnvError};
use crate::nn::{Activation, AdamConfig, GroupOptimizer};
use crate::policy::{MlpInit, MlpPolicy, MlpPolicyConfig, Policy};
use crate::rl::critic::Critic;
use crate::rl::episodes::{mean_return, run_episodes, EpisodeOptions};
use crate::rl::RlError;
use crate::rng::{rng as seeded, stream};

/// Everything the classical PPO loop needs, one documented field per hyperparameter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoTrainConfig {
    /// Environment copies stepped together.
    pub num_envs: usize,
    /// Steps per copy per iteration (the rollout is `num_envs × num_steps`).
    pub num_steps: usize,
    /// Environment-step budget.
    pub total_timesteps: u64,
    /// Adam learning rate (shared by the policy, log-std and value groups).
    pub learning_rate: f64,
    /// Anneal the learning rate linearly to 0 over the budget.
    pub anneal_lr: bool,
    /// Anneal the clip range ε linearly to 0 over the budget.
    pub anneal_clip: bool,
    /// Adam ε.
    pub adam_eps: f64,
    /// Per-group global gradient-norm bound (0: no clipping).
    pub max_grad_norm: f64,
    /// GAE and the update (eq 11–17).
    pub ppo: PpoConfig,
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
    /// Stop training once an evaluation's mean return reaches `target_return`.
    pub stop_at_target: bool,
    pub target_return: f64,
    /// Return the policy of the best evaluation instead of the last one (an expert may be
    /// chosen on the true return, as rl-baselines3-zoo's evaluation callback does).
    pub keep_best: bool,
}

impl Default for PpoTrainConfig {
    fn default() -> Self {
        Self::cartpole()
    }
}

impl PpoTrainConfig {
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
            max_grad_norm: 0.5,
            ppo: PpoConfig {
                gamma: 0.98,
                gae_lambda: 0.8,
                epochs: 20,
                minibatch_size: 256,
                ..PpoConfig::default()
            },
            policy_hidden: vec![64, 64],
            value_hidden: vec![64, 64],
            activation: Activation::Tanh,
            eval_every: 10,
            eval_episodes: 50,
            stop_at_target: true,
            target_return: 500.0,
            keep_best: true,
        }
    }

    /// rl-baselines3-zoo's Acrobot-v1 settings (16 envs × 256 steps, 4 epochs, λ 0.94,
    /// γ 0.99, lr 3e-4) without observation normalisation, stopping once 50 deterministic
    /// evaluation episodes average −75 (else keeping the best evaluated policy of the 1M
    /// steps): the policy that first averaged −80 recorded −86.5 over 100 other episodes.
    pub fn acrobot() -> Self {
        Self {
            num_envs: 16,
            num_steps: 256,
            total_timesteps: 1_000_000,
            learning_rate: 3e-4,
            anneal_lr: false,
            anneal_clip: false,
            ppo: PpoConfig {
                gamma: 0.99,
                gae_lambda: 0.94,
                epochs: 4,
                minibatch_size: 256,
                ..PpoConfig::default()
            },
            eval_every: 5,
            target_return: -75.0,
            ..Self::cartpole()
        }
    }

    /// The preset for a task id (CartPole's settings for other classic tasks).
    pub fn for_env(id: &str) -> Self {
        match id {
            "Acrobot-v1" => Self::acrobot(),
            _ => Self::cartpole(),
        }
    }

    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), RlError> {
        for (f, v) in [
            ("num_envs", self.num_envs),
            ("num_steps", self.num_steps),
            ("eval_episodes", self.eval_episodes),
        ] {
            if v == 0 {
                return Err(RlError::config(f, "must be at least 1"));
            }
        }
        if self.total_timesteps < (self.num_envs * self.num_steps) as u64 {
            return Err(RlError::config(
                "total_timesteps",
                "must cover at least one rollout (num_envs × num_steps)",
            ));
        }
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return Err(RlError::config(
                "learning_rate",
                format!("must be > 0, got {}", self.learning_rate),
            ));
        }
        if !(self.max_grad_norm >= 0.0 && self.max_grad_norm.is_finite()) {
            return Err(RlError::config(
                "max_grad_norm",
                "must be 0 (off) or positive",
            ));
        }
        self.ppo.validate("ppo.")
    }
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
    /// Mean deterministic evaluation return (NaN when not evaluated this iteration).
    pub eval_return: f64,
    pub stats: UpdateStats,
}

/// A trained PPO agent and how it got there.
pub struct PpoOutcome {
    pub policy: MlpPolicy,
    pub critic: Critic,
    pub env_steps: u64,
    pub wall_seconds: f64,
    /// `(env_steps, wall_seconds)` when an evaluation first reached `target_return`.
    pub reached_target: Option<(u64, f64)>,
}

/// Train an MLP policy with PPO on `num_envs` copies made by `make_env`.
/// `on_iteration` sees every log line (progress bars, CSV).
pub fn train(
    make_env: &dyn Fn() -> Result<Box<dyn Env>, EnvError>,
    cfg: &PpoTrainConfig,
    seed: u64,
    on_iteration: &mut dyn FnMut(&IterationLog),
) -> Result<PpoOutcome, RlError> {
    cfg.validate()?;
    let device = Device::Cpu;
    let start = Instant::now();
    let copies = (0..cfg.num_envs)
        .map(|_| make_env())
        .collect::<Result<_, _>>()?;
    let venv = crate::envs::VecEnv::new(copies)?;
    let (obs_dim, action_space) = (venv.obs_dim(), venv.action_space());
    let mut init_rng = seeded(seed);
    let pcfg = MlpPolicyConfig {
        hidden: cfg.policy_hidden.clone(),
        activation: cfg.activation,
        init_log_std: 0.0,
        init: MlpInit::Orthogonal,
    };
    let policy = MlpPolicy::new(obs_dim, &action_space, &pcfg, &mut init_rng, &device)?;
    let critic = Critic::new(
        obs_dim,
        &cfg.value_hidden,
        cfg.activation,
        MlpInit::Orthogonal,
        &mut init_rng,
        &device,
    )?;
    let adam = AdamConfig::new(cfg.learning_rate)
        .with_eps(cfg.adam_eps)
        .with_max_grad_norm((cfg.max_grad_norm > 0.0).then_some(cfg.max_grad_norm));
    let mut groups: Vec<_> = policy
        .param_groups()
        .into_iter()
        .map(|g| (g, adam.clone()))
        .collect();
    groups.push((critic.param_group(), adam));
    let mut optimizer = GroupOptimizer::new(groups)?;
    let lr0 = optimizer.learning_rates();
    let mut collector = RolloutCollector::new(venv, seed, stream(seed, 1 << 32), &device)?;
    let mut update_rng = stream(seed, 2 << 32);
    let iterations = (cfg.total_timesteps / (cfg.num_envs * cfg.num_steps) as u64) as usize;
    let mut reached_target = None;
    let mut best: Option<(f64, MlpPolicy)> = None;
    for iteration in 1..=iterations {
        let frac = 1.0 - (iteration - 1) as f64 / iterations as f64;
        if cfg.anneal_lr {
            optimizer.set_lr_fraction(&lr0, frac);
        }
        let clip_coef = cfg.ppo.clip_coef * if cfg.anneal_clip { frac } else { 1.0 };

        // Collect a rollout, estimate advantages (eq 16), update (eq 11–17).
        let rollout = collector.collect(&policy, &critic, cfg.num_steps)?;
        let batch = Batch::from_rollout(&rollout, cfg.ppo.gamma, cfg.ppo.gae_lambda, None);
        let mut learner = Learner {
            policy: &policy,
            critic: &critic,
            optimizer: &mut optimizer,
        };
        let stats = update(
            &mut learner,
            &batch,
            &cfg.ppo,
            clip_coef,
            true,
            &mut update_rng,
        )
        .map_err(|e| e.at_iteration(iteration, "lower learning_rate or max_grad_norm"))?;

        // Evaluate (the true return; only for stopping an expert's training) and log.
        let evaluate_now =
            cfg.eval_every > 0 && (iteration % cfg.eval_every == 0 || iteration == iterations);
        let eval_return = if evaluate_now {
            let eps = run_episodes(
                make_env,
                &policy,
                &EpisodeOptions::evaluation(cfg.eval_episodes, seed ^ 0xE7A1),
            )?;
            mean_return(&eps)
        } else {
            f64::NAN
        };
        let wall_seconds = start.elapsed().as_secs_f64();
        let finished = &rollout.episodes;
        on_iteration(&IterationLog {
            iteration,
            env_steps: collector.env_steps(),
            wall_seconds,
            sps: collector.env_steps() as f64 / wall_seconds.max(1e-9),
            episodic_return: finished.iter().map(|e| e.episode_return).sum::<f64>()
                / finished.len() as f64,
            episodes: finished.len(),
            learning_rate: optimizer.learning_rates()[0],
            clip_coef,
            eval_return,
            stats,
        });
        if cfg.keep_best && eval_return > best.as_ref().map_or(f64::NEG_INFINITY, |b| b.0) {
            best = Some((eval_return, policy.deep_copy()?));
        }
        if eval_return >= cfg.target_return && reached_target.is_none() {
            reached_target = Some((collector.env_steps(), wall_seconds));
            if cfg.stop_at_target {
                break;
            }
        }
    }
    Ok(PpoOutcome {
        policy: best.map_or(policy, |b| b.1),
        critic,
        env_steps: collector.env_steps(),
        wall_seconds: start.elapsed().as_secs_f64(),
        reached_target,
    })
}
