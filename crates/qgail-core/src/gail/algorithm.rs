//! Algorithm 1 (QGAIL; classical GAIL with an MLP policy), one iteration read top to bottom
//! in [`Gail::iteration`]:
//!
//! ```text
//! for i = 0, 1, 2, …
//!   2: sample trajectories with π_θi                      (rl::ppo::RolloutCollector)
//!   3: update D by eq 22 on policy vs expert pairs         (Discriminator::update)
//!      relabel every step with e_t (eq 16 or a variant)    (Discriminator::reward)
//!      advantages by truncated GAE (eq 16)                 (rl::ppo::Batch)
//!   4: PPO step on θ, clipped surrogate (eq 11–12, 23)     (rl::ppo::update)
//!   5: value step on w_v, squared error (eq 17, 24)        (rl::ppo::update)
//! ```
//!
//! The environment's own reward is never used for training: it is only recorded as the
//! "true return" of finished episodes. Evaluation, metrics, checkpoints and timing of the
//! whole run are hooks around this loop, in [`super::run`].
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
use std::time::Instant;

use candle_core::Device;

use super::build::{adam, build_policy, group_lr, group_optimizers};
use super::config::GailConfig;
use super::discriminator::{DiscStats, Discriminator};
use super::pairs::Pairs;
use crate::envs::Space;
use crate::nn::GroupOptimizer;
use crate::policy::{MlpInit, Policy};
use crate::rl::critic::Critic;
use crate::rl::ppo::{update, Batch, Learner, RolloutCollector, UpdateStats};
use crate::rl::{NonFinite, RlError};
use crate::rng::{stream, Rng};

/// Seed streams of a run (fixed, so changing one network's size reshuffles nothing else).
pub mod streams {
    pub const POLICY_INIT: u64 = 1001;
    pub const VALUE_INIT: u64 = 1002;
    pub const DISC_INIT: u64 = 1003;
    pub const SAMPLING: u64 = 1004;
    pub const BC: u64 = 1005;
    pub const DISC_BATCHES: u64 = 1006;
    pub const PPO_MINIBATCHES: u64 = 1007;
    pub const EVAL: u64 = 2000;
    pub const BC_EVAL: u64 = 9998;
    pub const FINAL_EVAL: u64 = 9999;
}

/// What one iteration measured.
#[derive(Clone, Debug, Default)]
pub struct IterationStats {
    /// True returns of the episodes that ended during the rollout (never trained on).
    pub episode_returns: Vec<f64>,
    /// Their final QFIs (sensor only).
    pub episode_qfis: Vec<f64>,
    pub disc: DiscStats,
    /// Mean e_t over the rollout's steps.
    pub expert_reward: f64,
    pub ppo: UpdateStats,
    /// Seconds spent collecting, on D (update and rewards), and on GAE + PPO.
    pub collect_s: f64,
    pub disc_s: f64,
    pub update_s: f64,
}

/// Everything Algorithm 1 trains, plus the environments it samples from.
pub struct Gail {
    pub cfg: GailConfig,
    pub action_space: Space,
    pub policy: Box<dyn Policy>,
    pub critic: Critic,
    /// One Adam per policy group, then `value`.
    pub(super) optimizer: GroupOptimizer,
    pub disc: Discriminator,
    pub(super) expert: Pairs,
    pub(super) collector: RolloutCollector,
    pub(super) disc_rng: Rng,
    pub(super) update_rng: Rng,
    /// Iterations completed.
    pub iteration: usize,
    base_lrs: Vec<f64>,
    /// Per-iteration learning-rate decay of each group, in group order.
    lr_decays: Vec<f64>,
}

impl Gail {
    /// Build policy, value network, discriminator and environments for `cfg` (seeded by
    /// `cfg.seed`), imitating `expert`.
    pub fn new(cfg: GailConfig, expert: Pairs) -> anyhow::Result<Self> {
        let dev = Device::Cpu;
        let envs = crate::tasks::make_vec(&cfg.env, cfg.num_envs)?;
        let (obs_dim, action_space) = (envs.obs_dim(), envs.action_space());
        if expert.obs_dim != obs_dim || expert.act_dim != action_space.dim() {
            anyhow::bail!(crate::failure::BadInput(format!(
                "expert pairs have observation/action dims {}/{}, {} has {}/{}",
                expert.obs_dim,
                expert.act_dim,
                cfg.env,
                obs_dim,
                action_space.dim()
            )));
        }
        let s = cfg.seed;
        let policy = build_policy(
            &cfg,
            obs_dim,
            &action_space,
            &mut stream(s, streams::POLICY_INIT),
            &dev,
        )?;
        let v = &cfg.value;
        let critic = Critic::new(
            obs_dim,
            &v.hidden,
            v.activation,
            MlpInit::Uniform,
            &mut stream(s, streams::VALUE_INIT),
            &dev,
        )?;
        // After a warm start the policy groups run at `bc.gail_lr_scale` × their rates.
        let policy_lr_scale = if cfg.bc.epochs > 0 {
            cfg.bc.gail_lr_scale
        } else {
            1.0
        };
        let mut groups = group_optimizers(&cfg, policy.as_ref(), policy_lr_scale);
        groups.push((critic.param_group(), adam(v.lr, 0.0, v.max_grad_norm, 0.0)));
        let optimizer = GroupOptimizer::new(groups)?;
        let disc =
            Discriminator::new(&cfg.disc, &expert, &mut stream(s, streams::DISC_INIT), &dev)?;
        let collector = RolloutCollector::new(envs, s, stream(s, streams::SAMPLING), &dev)?;
        let base_lrs = optimizer.learning_rates();
        let lr_decays = optimizer
            .names()
            .iter()
            .map(|n| super::build::group_decay(&cfg, n))
            .collect();
        Ok(Self {
            action_space,
            policy,
            critic,
            optimizer,
            disc,
            expert,
            collector,
            disc_rng: stream(s, streams::DISC_BATCHES),
            update_rng: stream(s, streams::PPO_MINIBATCHES),
            iteration: 0,
            base_lrs,
            lr_decays,
            cfg,
        })
    }

    /// Environment steps taken so far.
    pub fn env_steps(&self) -> u64 {
        self.collector.env_steps()
    }

    /// One iteration of Algorithm 1 (see the module docs).
    pub fn iteration(&mut self) -> Result<IterationStats, RlError> {
        let cfg = &self.cfg;
        let i = self.iteration;
        // Learning-rate schedules: linear annealing (all groups) and exponential decay per
        // policy group, lr_g(i) = lr_g · (1 − i/iterations) · γ_g^i.
        let decays = &self.lr_decays;
        if cfg.anneal_lr || decays.iter().any(|&g| g != 1.0) {
            let linear = if cfg.anneal_lr {
                1.0 - i as f64 / cfg.iterations as f64
            } else {
                1.0
            };
            let factors: Vec<f64> = decays.iter().map(|g| linear * g.powi(i as i32)).collect();
            self.optimizer.set_lr_factors(&self.base_lrs, &factors);
        }
        let diverged = |e: RlError| {
            let hint = divergence_hint(cfg, &e);
            e.at_iteration(i + 1, &hint)
        };

        // Line 2: sample trajectories with π_θi.
        let t = Instant::now();
        let steps = cfg.steps_per_iter / cfg.num_envs;
        let mut rollout = self
            .collector
            .collect(self.policy.as_ref(), &self.critic, steps)?;
        let collect_s = t.elapsed().as_secs_f64();

        // Line 3: update D on the policy's pairs against the expert's (eq 22) ...
        let t = Instant::now();
        let pairs = Pairs::from_rollout(&rollout, &self.action_space, cfg.disc.absorbing);
        let disc = self
            .disc
            .update(&pairs, &self.expert, &mut self.disc_rng)
            .map_err(diverged)?;
        // ... and relabel every step with e_t; absorbing pairs are not steps of the rollout.
        let all = self.disc.reward(&pairs)?;
        let mut rewards: Vec<f32> = all
            .iter()
            .zip(&pairs.absorbing)
            .filter(|(_, &flag)| flag < 0.5)
            .map(|(&r, _)| r)
            .collect();
        let expert_reward = rewards.iter().map(|&r| r as f64).sum::<f64>() / rewards.len() as f64;
        if cfg.disc.norm_reward {
            let s = std_dev(&rewards).max(1e-8) as f32;
            rewards.iter_mut().for_each(|r| *r /= s);
        }
        let absorbing_value = if cfg.disc.absorbing {
            Some(self.disc.absorbing_reward()? / (1.0 - cfg.ppo.gamma as f32))
        } else {
            None
        };
        rollout.rewards = rewards;
        let disc_s = t.elapsed().as_secs_f64();

        // Advantages by truncated GAE (eq 16), then lines 4–5: the PPO step on θ (eq 11–12, 23)
        // and the value step on w_v (eq 17, 24), each group with its own Adam.
        let t = Instant::now();
        let batch =
            Batch::from_rollout(&rollout, cfg.ppo.gamma, cfg.ppo.gae_lambda, absorbing_value);
        let mut learner = Learner {
            policy: self.policy.as_ref(),
            critic: &self.critic,
            optimizer: &mut self.optimizer,
        };
        let train_policy = i >= cfg.bc.hold_iterations;
        let ppo = update(
            &mut learner,
            &batch,
            &cfg.ppo,
            cfg.ppo.clip_coef,
            train_policy,
            &mut self.update_rng,
        )
        .map_err(diverged)?;
        let update_s = t.elapsed().as_secs_f64();
        if let Some(group) = self.optimizer.non_finite_params()? {
            return Err(diverged(RlError::NonFinite {
                site: NonFinite::Parameter { group },
            }));
        }
        self.iteration += 1;

        let episode_qfis = (0..rollout.len())
            .filter(|&k| rollout.terminated[k] || rollout.truncated[k])
            .filter_map(|k| rollout.infos[k].qfi)
            .collect();
        Ok(IterationStats {
            episode_returns: rollout.episodes.iter().map(|e| e.episode_return).collect(),
            episode_qfis,
            disc,
            expert_reward,
            ppo,
            collect_s,
            disc_s,
            update_s,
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
        m.insert("value".into(), self.critic.net().num_params());
        m.insert("disc".into(), self.disc.net().num_params());
        m
    }

    /// Names of the groups whose gradient norms are logged (policy groups, value, disc).
    /// The learning rate each optimizer group used in the last iteration (policy groups,
    /// then `value`), after the schedules.
    pub fn learning_rates(&self) -> Vec<(String, f64)> {
        self.optimizer
            .names()
            .into_iter()
            .zip(self.optimizer.learning_rates())
            .collect()
    }

    pub fn group_names(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .optimizer
            .groups()
            .iter()
            .map(|o| o.name().to_string())
            .collect();
        v.push("disc".into());
        v
    }

    /// The behaviour-cloning warm start ([`super::bc`]) on the expert pairs.
    pub fn behaviour_clone(&mut self) -> anyhow::Result<super::bc::BcStats> {
        let mut rng = stream(self.cfg.seed, streams::BC);
        super::bc::pretrain(
            self.policy.as_ref(),
            &self.cfg,
            &self.expert,
            &self.action_space,
            &mut rng,
            &Device::Cpu,
        )
    }
}

fn std_dev(x: &[f32]) -> f64 {
    let n = x.len().max(1) as f64;
    let m = x.iter().map(|&v| v as f64).sum::<f64>() / n;
    (x.iter().map(|&v| (v as f64 - m).powi(2)).sum::<f64>() / n).sqrt()
}

/// The likely causes of a non-finite value, naming the keys to change.
fn divergence_hint(cfg: &GailConfig, e: &RlError) -> String {
    let site = match e {
        RlError::NonFinite { site } => Some(site),
        _ => None,
    };
    let group = site.and_then(NonFinite::group).unwrap_or("");
    if matches!(site, Some(NonFinite::DiscriminatorLoss)) || group == "disc" {
        return format!(
            "disc.lr = {} is too large, or an extreme value in the expert file {}",
            cfg.disc.lr, cfg.expert
        );
    }
    if matches!(site, Some(NonFinite::ValueEstimate | NonFinite::ValueLoss)) || group == "value" {
        return format!(
            "value.lr = {} is too large (or set value.max_grad_norm)",
            cfg.value.lr
        );
    }
    if !group.is_empty() {
        return format!("the learning rate of group `{group}` ({}) is too large; lower it or bound the group's gradient (policy.clip_value, policy.max_grad_norm)", group_lr(cfg, group));
    }
    format!("a learning rate is too large (policy.lr_*, value.lr = {}, disc.lr = {}), or an extreme value in the expert file {}", cfg.value.lr, cfg.disc.lr, cfg.expert)
}
