//! Parallel-worker PPO ("A3C+PPO", table D1), the expert for the quantum sensor.
//!
//! A3C runs `workers` actors, each with its own copy of the environment, pushing gradients
//! to a global actor–critic asynchronously; table D1 combines this with PPO's clipped
//! objective. Here the workers are *synchronous* and deterministic, and everything else is
//! the one PPO of [`crate::rl::ppo`]:
//! 1. the `workers` environments step in lockstep with the current Gaussian policy (eq 7)
//!    for `steps_per_worker` transitions each (one sensor episode, T/Δt);
//! 2. GAE (eq 16, λ = 1 by default: the discounted return minus the critic's value,
//!    bootstrapped at truncation);
//! 3. the PPO update with one minibatch per worker ([`Minibatches::PerEnv`]) in a seeded
//!    shuffled order, advantages standardised over the whole iteration — what A3C's gradient
//!    pushes do, in a fixed order, with PPO's ratio against the collecting policy;
//! 4. what is A3C+PPO's own: an optional linear schedule of log σ instead of training it,
//!    and a deterministic evaluation episode every `eval_every` iterations that keeps the
//!    best policy so far (by final QFI where the environment reports one, else by return).
//!
//! Sampled actions go unclipped to the environment, which clips them to its bound;
//! log-probabilities are of the unclipped sample (as Stable-Baselines3 does).

use std::time::Instant;

use candle_core::{Device, Tensor};
use serde::{Deserialize, Serialize};

use super::critic::Critic;
use super::episodes::{run_episodes, EpisodeOptions};
use super::ppo::{update, AdvNorm, Batch, Learner, Minibatches, PpoConfig, RolloutCollector};
use super::RlError;
use crate::envs::{Env, EnvError, Space, VecEnv};
use crate::nn::{Activation, AdamConfig, GroupOptimizer};
use crate::policy::{MlpInit, MlpPolicy, MlpPolicyConfig, Policy};
use crate::rng::stream;

/// Every A3C+PPO hyperparameter; [`A3cPpoConfig::paper`] is table D1's sensor column.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct A3cPpoConfig {
    /// Number of parallel workers (environment copies).
    pub workers: usize,
    /// Transitions each worker collects per iteration (T/Δt: one sensor episode).
    pub steps_per_worker: usize,
    /// Training iterations (collect + update).
    pub iterations: usize,
    /// GAE and the update; `minibatches` should stay `per_env` (one per worker).
    pub ppo: PpoConfig,
    /// Hidden widths of the policy mean network.
    pub policy_hidden: Vec<usize>,
    /// Hidden widths of the value network.
    pub value_hidden: Vec<usize>,
    /// Hidden activation of both networks.
    pub activation: Activation,
    /// Adam learning rate of the policy (mean network and log σ).
    pub policy_lr: f64,
    /// Adam learning rate of the value network.
    pub value_lr: f64,
    /// Initial log standard deviation of every action dimension.
    pub log_std_init: f64,
    /// Do not train log σ: anneal it linearly from `log_std_init` (first iteration) to
    /// `log_std_final` (last iteration), so late iterations refine a precise policy.
    pub anneal_log_std: bool,
    pub log_std_final: f64,
    /// Global gradient-norm clip per group (0 disables it).
    pub max_grad_norm: f64,
    /// Deterministic evaluation every this many iterations (0: only after the last one).
    pub eval_every: usize,
    /// Seed of every random choice of the run.
    pub seed: u64,
}

impl Default for A3cPpoConfig {
    fn default() -> Self {
        Self::final_qfi()
    }
}

impl A3cPpoConfig {
    /// Table D1 (quantum sensor): 20 workers, γ 0.9, entropy 1e-3, clip 0.12, 10 epochs,
    /// one episode (T/Δt = 50 steps at T = 5) per worker, policy 3 layers of 200, value
    /// 3 layers of 128, ReLU. Not in the table, chosen by us: GAE λ 1, learning rates
    /// 3e-4 / 1e-3, initial σ = e^−0.5, gradient clip 0.5, 300 iterations.
    pub fn paper() -> Self {
        Self {
            workers: 20,
            steps_per_worker: 50,
            iterations: 300,
            ppo: PpoConfig {
                gamma: 0.9,
                gae_lambda: 1.0,
                clip_coef: 0.12,
                epochs: 10,
                minibatches: Minibatches::PerEnv,
                ent_coef: 1e-3,
                vf_coef: 0.5,
                norm_adv: AdvNorm::Batch,
                ..PpoConfig::default()
            },
            policy_hidden: vec![200, 200],
            value_hidden: vec![128, 128],
            activation: Activation::Relu,
            policy_lr: 3e-4,
            value_lr: 1e-3,
            log_std_init: -0.5,
            anneal_log_std: false,
            log_std_final: -0.5,
            max_grad_norm: 0.5,
            eval_every: 10,
            seed: 0,
        }
    }

    /// Measured for the final QFI (the default of `qgail expert --algo a3c-ppo`): table D1
    /// with γ = 1 instead of 0.9, log σ annealed from 0.5 to −2.5 (wide exploration first:
    /// GRAPE's optimum opens with a kick of |μ| ≈ 2.4), and an evaluation every 2 iterations.
    /// Eq 33 also pays for the QFI at every intermediate step; with C = 10 the policy that
    /// maximises that return ends below the final-QFI optimum (measured: return 54 at final
    /// QFI 14.44, where GRAPE's controls give return 38.5 and QFI 15.22), so the expert
    /// command trains this preset with C = 1000 unless `--env-set final_factor=…` is given.
    pub fn final_qfi() -> Self {
        let paper = Self::paper();
        Self {
            ppo: PpoConfig {
                gamma: 1.0,
                ..paper.ppo.clone()
            },
            log_std_init: 0.5,
            anneal_log_std: true,
            log_std_final: -2.5,
            eval_every: 2,
            ..paper
        }
    }

    /// A named preset: `final-qfi` ([`Self::final_qfi`]) or `paper` ([`Self::paper`]).
    pub fn preset(name: &str) -> Result<Self, RlError> {
        match name {
            "final-qfi" => Ok(Self::final_qfi()),
            "paper" => Ok(Self::paper()),
            other => Err(RlError::config(
                "preset",
                format!("unknown A3C+PPO preset `{other}` (known: final-qfi, paper)"),
            )),
        }
    }

    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), RlError> {
        for (field, v) in [
            ("workers", self.workers),
            ("steps_per_worker", self.steps_per_worker),
            ("iterations", self.iterations),
        ] {
            if v == 0 {
                return Err(RlError::config(field, "must be at least 1"));
            }
        }
        for (field, v) in [("policy_lr", self.policy_lr), ("value_lr", self.value_lr)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(RlError::config(field, "must be a positive number"));
            }
        }
        if !(self.max_grad_norm >= 0.0 && self.max_grad_norm.is_finite()) {
            return Err(RlError::config(
                "max_grad_norm",
                "must be 0 or a positive number",
            ));
        }
        for (field, v) in [
            ("log_std_init", self.log_std_init),
            ("log_std_final", self.log_std_final),
        ] {
            if !v.is_finite() {
                return Err(RlError::config(field, "must be finite"));
            }
        }
        self.ppo.validate("ppo.")
    }
}

/// One row of the training log, per iteration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct A3cPpoLogRow {
    pub iteration: usize,
    pub env_steps: u64,
    pub policy_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    pub approx_kl: f64,
    pub clip_fraction: f64,
    pub explained_variance: f64,
    /// Mean return of the training episodes finished in this iteration (NaN if none).
    pub episodic_return: f64,
    /// Mean final QFI of those episodes (NaN if the environment reports none).
    pub episodic_final_qfi: f64,
    pub std_mean: f64,
    /// Deterministic evaluation (NaN when not evaluated this iteration).
    pub eval_return: f64,
    pub eval_final_qfi: f64,
    pub steps_per_second: f64,
    /// Seconds since training started.
    pub wall_seconds: f64,
}

/// The result of [`train`].
pub struct A3cPpoOutcome {
    /// The best policy seen at an evaluation.
    pub policy: MlpPolicy,
    /// Its deterministic evaluation: return and final QFI (NaN if not reported).
    pub best_eval_return: f64,
    pub best_eval_final_qfi: f64,
    pub env_steps: u64,
    pub wall_seconds: f64,
}

fn mean_or_nan(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// Train A3C+PPO on `cfg.workers` copies made by `make_env`; the evaluation episodes run on
/// fresh copies. `on_log` sees each iteration's row as it is made.
pub fn train(
    cfg: &A3cPpoConfig,
    make_env: &dyn Fn() -> Result<Box<dyn Env>, EnvError>,
    mut on_log: impl FnMut(&A3cPpoLogRow),
) -> Result<A3cPpoOutcome, RlError> {
    cfg.validate()?;
    let dev = Device::Cpu;
    let copies = (0..cfg.workers)
        .map(|_| make_env())
        .collect::<Result<_, _>>()?;
    let venv = VecEnv::new(copies)?;
    let (obs_dim, space) = (venv.obs_dim(), venv.action_space());
    let Space::Box { low, .. } = &space else {
        return Err(RlError::config(
            "env",
            format!(
                "A3C+PPO needs a continuous (box) action space, {} has discrete actions",
                venv.id()
            ),
        ));
    };
    let act_dim = low.len();
    let mut init_rng = stream(cfg.seed, 0);
    let pcfg = MlpPolicyConfig {
        hidden: cfg.policy_hidden.clone(),
        activation: cfg.activation,
        init_log_std: cfg.log_std_init,
        init: MlpInit::Orthogonal,
    };
    let policy = MlpPolicy::new(obs_dim, &space, &pcfg, &mut init_rng, &dev)?;
    let critic = Critic::new(
        obs_dim,
        &cfg.value_hidden,
        cfg.activation,
        MlpInit::Orthogonal,
        &mut init_rng,
        &dev,
    )?;
    let clip = (cfg.max_grad_norm > 0.0).then_some(cfg.max_grad_norm);
    let mut groups: Vec<_> = policy
        .param_groups()
        .into_iter()
        .filter(|g| !(cfg.anneal_log_std && g.name == "log_std"))
        .map(|g| (g, AdamConfig::new(cfg.policy_lr).with_max_grad_norm(clip)))
        .collect();
    groups.push((
        critic.param_group(),
        AdamConfig::new(cfg.value_lr).with_max_grad_norm(clip),
    ));
    let mut optimizer = GroupOptimizer::new(groups)?;
    let mut collector = RolloutCollector::new(venv, cfg.seed, stream(cfg.seed, 1), &dev)?;
    let mut update_rng = stream(cfg.seed, 2);
    let eval = EpisodeOptions::evaluation(1, cfg.seed.wrapping_add(1_000_000));
    let start = Instant::now();
    let mut best: Option<(f64, f64, f64, MlpPolicy)> = None; // (score, return, qfi, policy)
    for iteration in 1..=cfg.iterations {
        if cfg.anneal_log_std {
            let frac = (iteration - 1) as f64 / (cfg.iterations.max(2) - 1) as f64;
            let ls = cfg.log_std_init + frac * (cfg.log_std_final - cfg.log_std_init);
            let var = policy.log_std().expect("a Gaussian policy has log σ");
            var.set(&Tensor::full(ls as f32, act_dim, &dev)?)?;
        }
        let rollout = collector.collect(&policy, &critic, cfg.steps_per_worker)?;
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
            cfg.ppo.clip_coef,
            true,
            &mut update_rng,
        )
        .map_err(|e| e.at_iteration(iteration, "lower policy_lr / value_lr"))?;

        let (mut eval_return, mut eval_qfi) = (f64::NAN, f64::NAN);
        let due = cfg.eval_every > 0 && iteration.is_multiple_of(cfg.eval_every);
        if due || iteration == cfg.iterations {
            let ep = run_episodes(make_env, &policy, &eval)?.remove(0);
            (eval_return, eval_qfi) = (ep.total_reward(), ep.final_qfi().unwrap_or(f64::NAN));
            let score = if eval_qfi.is_finite() {
                eval_qfi
            } else {
                eval_return
            };
            if best.as_ref().is_none_or(|(s, ..)| score > *s) {
                best = Some((score, eval_return, eval_qfi, policy.deep_copy()?));
            }
        }
        let finished = &rollout.episodes;
        let qfis: Vec<f64> = (0..rollout.len())
            .filter(|&k| rollout.terminated[k] || rollout.truncated[k])
            .filter_map(|k| rollout.infos[k].qfi)
            .collect();
        let std = policy
            .log_std()
            .expect("Gaussian")
            .as_tensor()
            .exp()?
            .to_vec1::<f32>()?;
        let wall = start.elapsed().as_secs_f64();
        on_log(&A3cPpoLogRow {
            iteration,
            env_steps: collector.env_steps(),
            policy_loss: stats.policy_loss,
            value_loss: stats.value_loss,
            entropy: stats.entropy,
            approx_kl: stats.approx_kl,
            clip_fraction: stats.clip_fraction,
            explained_variance: stats.explained_variance,
            episodic_return: mean_or_nan(
                &finished
                    .iter()
                    .map(|e| e.episode_return)
                    .collect::<Vec<_>>(),
            ),
            episodic_final_qfi: mean_or_nan(&qfis),
            std_mean: std.iter().map(|&s| s as f64).sum::<f64>() / std.len() as f64,
            eval_return,
            eval_final_qfi: eval_qfi,
            steps_per_second: collector.env_steps() as f64 / wall,
            wall_seconds: wall,
        });
    }
    let (_, best_eval_return, best_eval_final_qfi, policy) =
        best.expect("the last iteration always evaluates");
    Ok(A3cPpoOutcome {
        policy,
        best_eval_return,
        best_eval_final_qfi,
        env_steps: collector.env_steps(),
        wall_seconds: start.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_preset_is_table_d1() {
        let c = A3cPpoConfig::paper();
        c.validate().unwrap();
        assert_eq!((c.workers, c.ppo.epochs, c.steps_per_worker), (20, 10, 50));
        assert_eq!(
            (c.ppo.gamma, c.ppo.ent_coef, c.ppo.clip_coef),
            (0.9, 1e-3, 0.12)
        );
        assert_eq!(c.ppo.minibatches, Minibatches::PerEnv);
        let mut bad = c.clone();
        bad.ppo.clip_coef = 0.0;
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("`ppo.clip_coef`"));
        let q = A3cPpoConfig::final_qfi();
        assert_eq!(
            (q.ppo.gamma, q.anneal_log_std, q.log_std_final),
            (1.0, true, -2.5)
        );
    }
}
