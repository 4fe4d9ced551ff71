//! Parallel-worker PPO ("A3C+PPO", table D1), the expert for the quantum sensor.
//!
//! What the algorithm is. A3C runs `workers` actors, each with its own copy of the
//! environment; each collects a short batch with the global policy and pushes its gradient
//! to the global actor–critic, asynchronously. Table D1 combines this with PPO's clipped
//! objective (eq 11–12): each worker's batch is one episode of `T/Δt` steps, and the update
//! is repeated for several epochs. Here the workers are *synchronous* and deterministic:
//! 1. all `workers` environments step in lockstep with the current policy (one batched
//!    forward pass per step), each worker drawing from its own seeded RNG stream, until each
//!    has `steps_per_worker` transitions (auto-reset on episode end);
//! 2. advantages per worker by GAE (eq 16) with `gae_lambda = 1` by default, i.e. A3C's
//!    discounted return minus the critic's value, bootstrapped at truncation; returns
//!    `R = A + V` are the critic targets (eq 17);
//! 3. `epochs` passes; in each pass the worker batches are applied one after another in a
//!    seeded shuffled order, one Adam step per worker batch, on
//!    `L = −L^CLIP + c_v (V − R)² − c_e H[π]` — what A3C's asynchronous gradient pushes do,
//!    in a fixed order, with PPO's ratio against the policy that collected the data;
//! 4. every `eval_every` iterations a deterministic (mean-action) episode is run and the best
//!    policy so far is kept (ranked by the final QFI when the environment reports one,
//!    otherwise by return).
//!
//! The Gaussian policy (eq 7) has a state-independent trainable log-std; sampled actions
//! are passed unclipped to the environment, which clips them to its bound, and
//! log-probabilities are of the unclipped sample (as Stable-Baselines3 does).

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use candle_core::{DType, Device, Tensor, Var};
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::envs::{Action, Env, EnvError, Space};
use crate::nn::{
    load_mlp_checkpoint, save_checkpoint, Activation, Adam, AdamConfig, CheckpointError, Init, Mlp,
    MlpConfig, NnError,
};
use crate::policy::{ActionDist, ParamGroup, Policy};
use crate::rng::{stream, Rng};

/// Every A3C+PPO hyperparameter; [`A3cPpoConfig::paper`] is table D1's sensor column.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct A3cPpoConfig {
    /// Number of parallel workers (environment copies).
    pub workers: usize,
    /// Transitions each worker collects per iteration (T/Δt: one sensor episode).
    pub steps_per_worker: usize,
    /// Training iterations (collect + update).
    pub iterations: usize,
    /// Discount rate γ.
    pub gamma: f64,
    /// GAE λ (eq 16); 1 gives A3C's discounted-return advantage.
    pub gae_lambda: f64,
    /// PPO clip range ε (eq 12).
    pub clip: f64,
    /// Passes over the workers' batches per iteration.
    pub epochs: usize,
    /// Entropy weight c_e.
    pub entropy_coef: f64,
    /// Value-loss weight c_v.
    pub value_coef: f64,
    /// Normalise advantages over the whole iteration's batch.
    pub normalize_advantages: bool,
    /// Hidden widths of the policy mean network.
    pub policy_hidden: Vec<usize>,
    /// Hidden widths of the value network.
    pub value_hidden: Vec<usize>,
    /// Hidden activation of both networks.
    pub activation: Activation,
    /// Adam learning rate of the policy (mean network and log-std).
    pub policy_lr: f64,
    /// Adam learning rate of the value network.
    pub value_lr: f64,
    /// Initial log standard deviation of every action dimension.
    pub log_std_init: f64,
    /// If set, log σ is not trained but annealed linearly from `log_std_init` (first
    /// iteration) to this value (last iteration), so late iterations refine a precise policy.
    #[serde(default)]
    pub log_std_final: Option<f64>,
    /// Global gradient-norm clip per network (0 disables it).
    pub max_grad_norm: f64,
    /// Deterministic evaluation every this many iterations (0: only after the last one).
    pub eval_every: usize,
    /// Seed of every random choice of the run.
    pub seed: u64,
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
            gamma: 0.9,
            gae_lambda: 1.0,
            clip: 0.12,
            epochs: 10,
            entropy_coef: 1e-3,
            value_coef: 0.5,
            normalize_advantages: true,
            policy_hidden: vec![200, 200],
            value_hidden: vec![128, 128],
            activation: Activation::Relu,
            policy_lr: 3e-4,
            value_lr: 1e-3,
            log_std_init: -0.5,
            log_std_final: None,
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
        Self {
            gamma: 1.0,
            log_std_init: 0.5,
            log_std_final: Some(-2.5),
            eval_every: 2,
            ..Self::paper()
        }
    }

    /// A named preset: `final-qfi` ([`Self::final_qfi`]) or `paper` ([`Self::paper`]).
    pub fn preset(name: &str) -> Result<Self, A3cPpoError> {
        match name {
            "final-qfi" => Ok(Self::final_qfi()),
            "paper" => Ok(Self::paper()),
            other => Err(A3cPpoError::Config {
                field: "preset".into(),
                reason: format!("unknown A3C+PPO preset `{other}` (known: final-qfi, paper)"),
            }),
        }
    }

    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), A3cPpoError> {
        let bad = |field: &str, reason: &str| {
            Err(A3cPpoError::Config {
                field: field.into(),
                reason: reason.into(),
            })
        };
        for (field, v) in [
            ("workers", self.workers),
            ("steps_per_worker", self.steps_per_worker),
            ("iterations", self.iterations),
            ("epochs", self.epochs),
        ] {
            if v == 0 {
                return bad(field, "must be at least 1");
            }
        }
        for (field, v) in [("gamma", self.gamma), ("gae_lambda", self.gae_lambda)] {
            if !(0.0..=1.0).contains(&v) {
                return bad(field, "must lie in [0, 1]");
            }
        }
        if !(self.clip > 0.0 && self.clip < 1.0) {
            return bad("clip", "must lie in (0, 1)");
        }
        for (field, v) in [("policy_lr", self.policy_lr), ("value_lr", self.value_lr)] {
            if !(v > 0.0 && v.is_finite()) {
                return bad(field, "must be a positive number");
            }
        }
        for (field, v) in [
            ("entropy_coef", self.entropy_coef),
            ("value_coef", self.value_coef),
            ("max_grad_norm", self.max_grad_norm),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return bad(field, "must be 0 or a positive number");
            }
        }
        if !self.log_std_init.is_finite() {
            return bad("log_std_init", "must be finite");
        }
        if self.log_std_final.is_some_and(|v| !v.is_finite()) {
            return bad("log_std_final", "must be finite");
        }
        Ok(())
    }
}

/// What can go wrong in an A3C+PPO run.
#[derive(Debug, Error)]
pub enum A3cPpoError {
    #[error("A3C+PPO config field `{field}`: {reason}")]
    Config { field: String, reason: String },
    #[error("A3C+PPO needs a continuous (box) action space, but {env} has {got}")]
    Space { env: String, got: String },
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error(transparent)]
    Network(#[from] NnError),
    #[error("tensor error: {0}")]
    Tensor(#[from] candle_core::Error),
}

/// Gaussian MLP policy π(a|s) = N(μ_θ(s), diag e^{2 log σ}) (eq 7), log σ trainable and
/// state-independent. Checkpoint tensors `pi.layer{i}.*` and `pi.log_std`; metadata
/// `algo = a3c-ppo`, `mlp = <MlpConfig JSON>`.
#[derive(Clone, Debug)]
pub struct GaussianPolicy {
    mean: Mlp,
    log_std: Var,
}

impl GaussianPolicy {
    /// Hidden layers orthogonal with gain √2, the mean head with gain 0.01 (CleanRL).
    pub fn new(
        obs_dim: usize,
        hidden: &[usize],
        act_dim: usize,
        activation: Activation,
        log_std_init: f64,
        rng: &mut Rng,
    ) -> Result<Self, NnError> {
        let cfg = MlpConfig::new(obs_dim, hidden, act_dim)
            .with_activation(activation)
            .with_init(
                Init::Orthogonal {
                    gain: std::f64::consts::SQRT_2,
                },
                Init::Orthogonal { gain: 0.01 },
            );
        let mean = Mlp::new(cfg, rng, &Device::Cpu)?;
        let log_std = Var::from_tensor(&Tensor::full(log_std_init as f32, act_dim, &Device::Cpu)?)?;
        Ok(Self { mean, log_std })
    }

    /// Mean actions of one observation (the deterministic expert action).
    pub fn mean_action(&self, obs: &[f64]) -> candle_core::Result<Vec<f64>> {
        let x: Vec<f32> = obs.iter().map(|&v| v as f32).collect();
        let x = Tensor::from_vec(x, (1, obs.len()), &Device::Cpu)?;
        self.mean
            .forward(&x)?
            .squeeze(0)?
            .to_dtype(DType::F64)?
            .to_vec1::<f64>()
    }

    /// Current standard deviations e^{log σ}.
    pub fn std(&self) -> candle_core::Result<Vec<f64>> {
        self.log_std
            .as_tensor()
            .exp()?
            .to_dtype(DType::F64)?
            .to_vec1::<f64>()
    }

    fn named_vars(&self) -> Vec<(String, Var)> {
        let mut v = self.mean.named_vars("pi.");
        v.push(("pi.log_std".into(), self.log_std.clone()));
        v
    }

    /// Checkpoint entries: tensors `pi.layer{i}.*`, `pi.log_std` and the metadata
    /// `algo = a3c-ppo`, `mlp = <MlpConfig JSON>` that [`GaussianPolicy::load`] needs.
    pub fn checkpoint_entries(&self) -> (Vec<(String, Var)>, BTreeMap<String, String>) {
        let meta = BTreeMap::from([
            ("algo".to_string(), "a3c-ppo".to_string()),
            (
                "mlp".to_string(),
                serde_json::to_string(self.mean.config()).expect("MlpConfig serialises"),
            ),
        ]);
        (self.named_vars(), meta)
    }

    /// Save atomically to a safetensors file, with `extra` metadata.
    pub fn save(
        &self,
        path: &Path,
        extra: &BTreeMap<String, String>,
    ) -> Result<(), CheckpointError> {
        let (vars, mut meta) = self.checkpoint_entries();
        meta.extend(extra.iter().map(|(k, v)| (k.clone(), v.clone())));
        save_checkpoint(path, &vars, &meta)
    }

    /// Load a policy written by [`GaussianPolicy::save`].
    pub fn load(path: &Path) -> Result<Self, CheckpointError> {
        let (ckpt, cfg) = load_mlp_checkpoint(path, "a3c-ppo", "an A3C+PPO policy", &Device::Cpu)?;
        let format = |reason: String| CheckpointError::Format {
            path: path.to_path_buf(),
            reason,
        };
        let out = cfg.output;
        let policy = Self::new(
            cfg.input,
            &cfg.hidden,
            out,
            cfg.activation,
            0.0,
            &mut crate::rng::rng(0),
        )
        .map_err(|e| format(e.to_string()))?;
        // Keep the saved initialisation scheme in the config as well.
        let mean = Mlp::new(cfg, &mut crate::rng::rng(0), &Device::Cpu)
            .map_err(|e| format(e.to_string()))?;
        let policy = Self {
            mean,
            log_std: policy.log_std,
        };
        ckpt.restore(&policy.named_vars())?;
        Ok(policy)
    }
}

impl Policy for GaussianPolicy {
    fn dist(&self, obs: &Tensor) -> candle_core::Result<ActionDist> {
        Ok(ActionDist::Gaussian {
            mean: self.mean.forward(obs)?,
            log_std: self.log_std.as_tensor().clone(),
        })
    }

    fn param_groups(&self) -> Vec<ParamGroup> {
        let mut vars = self.mean.vars();
        vars.push(self.log_std.clone());
        vec![ParamGroup::new("policy", vars)]
    }
}

/// GAE (eq 16) over one worker's sequence. `values[t] = V(s_t)`, `next_values[t] = V(s_{t+1})`
/// of the true next state (before any reset), `terminated[t]` stops bootstrapping and
/// `episode_end[t]` (terminated or truncated) stops the advantage recursion.
/// Returns `(advantages, returns = advantages + values)`.
pub fn gae(
    rewards: &[f64],
    values: &[f64],
    next_values: &[f64],
    terminated: &[bool],
    episode_end: &[bool],
    gamma: f64,
    lambda: f64,
) -> (Vec<f64>, Vec<f64>) {
    let n = rewards.len();
    let mut adv = vec![0.0; n];
    let mut next_adv = 0.0;
    for t in (0..n).rev() {
        let bootstrap = if terminated[t] {
            0.0
        } else {
            gamma * next_values[t]
        };
        let delta = rewards[t] + bootstrap - values[t];
        let carry = if episode_end[t] {
            0.0
        } else {
            gamma * lambda * next_adv
        };
        adv[t] = delta + carry;
        next_adv = adv[t];
    }
    let ret = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, ret)
}

/// PPO's clipped surrogate (eq 12), to be maximised: mean of
/// `min(r A, clip(r, 1 − ε, 1 + ε) A)` with `r = exp(log π − log π_old)`.
/// Also returns the ratio, for `approx_kl` and `clip_fraction`.
pub fn clipped_surrogate(
    logp: &Tensor,
    old_logp: &Tensor,
    advantages: &Tensor,
    clip: f64,
) -> candle_core::Result<(Tensor, Tensor)> {
    let ratio = (logp - old_logp)?.exp()?;
    let unclipped = (&ratio * advantages)?;
    let clipped = (ratio.clamp(1.0 - clip, 1.0 + clip)? * advantages)?;
    Ok((unclipped.minimum(&clipped)?.mean_all()?, ratio))
}

/// One row of the training log, per iteration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct A3cPpoLogRow {
    pub iteration: usize,
    pub env_steps: usize,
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
    pub policy: GaussianPolicy,
    /// Its deterministic evaluation: return and final QFI (NaN if not reported).
    pub best_eval_return: f64,
    pub best_eval_final_qfi: f64,
    pub env_steps: usize,
    pub wall_seconds: f64,
    pub log: Vec<A3cPpoLogRow>,
}

/// One deterministic (mean-action) episode of at most `max_steps` steps from `reset(seed)`:
/// `(return, final QFI or NaN, steps)`.
pub fn evaluate(
    policy: &GaussianPolicy,
    env: &mut dyn Env,
    seed: u64,
    max_steps: usize,
) -> Result<(f64, f64, usize), A3cPpoError> {
    let mut obs = env.reset(Some(seed))?;
    let (mut ret, mut qfi) = (0.0, f64::NAN);
    for t in 0..max_steps {
        let step = env.step(&Action::Continuous(policy.mean_action(&obs)?))?;
        ret += step.reward;
        qfi = step.info.qfi.unwrap_or(f64::NAN);
        if step.terminated || step.truncated {
            return Ok((ret, qfi, t + 1));
        }
        obs = step.observation;
    }
    Ok((ret, qfi, max_steps))
}

/// One worker's transitions of an iteration, row-major.
#[derive(Default)]
struct WorkerBatch {
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f64>,
    terminated: Vec<bool>,
    episode_end: Vec<bool>,
}

/// Train A3C+PPO with `envs` (one per worker, `cfg.workers` of them) and evaluate on
/// `eval_env`. `on_log` sees each iteration's row as it is made.
pub fn train(
    cfg: &A3cPpoConfig,
    mut envs: Vec<Box<dyn Env>>,
    eval_env: &mut dyn Env,
    mut on_log: impl FnMut(&A3cPpoLogRow),
) -> Result<A3cPpoOutcome, A3cPpoError> {
    cfg.validate()?;
    if envs.len() != cfg.workers {
        return Err(A3cPpoError::Config {
            field: "workers".into(),
            reason: format!(
                "{} workers configured but {} environments given",
                cfg.workers,
                envs.len()
            ),
        });
    }
    let act_dim = match envs[0].action_space() {
        Space::Box { low, .. } => low.len(),
        other => {
            return Err(A3cPpoError::Space {
                env: envs[0].id().into(),
                got: format!("{other:?}"),
            })
        }
    };
    let obs_dim = envs[0].observation_space().dim();
    let (w_n, s_n) = (cfg.workers, cfg.steps_per_worker);
    let dev = Device::Cpu;

    let mut init_rng = stream(cfg.seed, 0);
    let mut shuffle_rng = stream(cfg.seed, 1);
    let mut worker_rngs: Vec<Rng> = (0..w_n).map(|w| stream(cfg.seed, 100 + w as u64)).collect();
    let policy = GaussianPolicy::new(
        obs_dim,
        &cfg.policy_hidden,
        act_dim,
        cfg.activation,
        cfg.log_std_init,
        &mut init_rng,
    )?;
    let value_cfg = MlpConfig::new(obs_dim, &cfg.value_hidden, 1)
        .with_activation(cfg.activation)
        .with_init(
            Init::Orthogonal {
                gain: std::f64::consts::SQRT_2,
            },
            Init::Orthogonal { gain: 1.0 },
        );
    let value = Mlp::new(value_cfg, &mut init_rng, &dev)?;
    let clip_norm = (cfg.max_grad_norm > 0.0).then_some(cfg.max_grad_norm);
    let opt_err = |e: crate::nn::OptimError| A3cPpoError::Config {
        field: "policy_lr/value_lr".into(),
        reason: e.to_string(),
    };
    let mut policy_opt = Adam::new(
        "policy",
        if cfg.log_std_final.is_some() {
            policy.mean.vars() // log σ follows the schedule instead
        } else {
            policy.param_groups().remove(0).vars
        },
        AdamConfig::new(cfg.policy_lr).with_max_grad_norm(clip_norm),
    )
    .map_err(opt_err)?;
    let mut value_opt = Adam::new(
        "value",
        value.vars(),
        AdamConfig::new(cfg.value_lr).with_max_grad_norm(clip_norm),
    )
    .map_err(opt_err)?;

    let mut obs: Vec<Vec<f64>> = Vec::with_capacity(w_n);
    for (w, env) in envs.iter_mut().enumerate() {
        obs.push(env.reset(Some(cfg.seed.wrapping_add(w as u64)))?);
    }
    let mut ep_return = vec![0.0; w_n];
    let eval_seed = cfg.seed.wrapping_add(1_000_000);
    let eval_steps = s_n.max(1) * 100;
    let start = Instant::now();
    let mut env_steps = 0usize;
    let mut best: Option<(f64, f64, f64, GaussianPolicy)> = None; // (score, return, qfi, policy)
    let mut log = Vec::with_capacity(cfg.iterations);

    for iteration in 1..=cfg.iterations {
        if let Some(end) = cfg.log_std_final {
            let frac = (iteration - 1) as f64 / (cfg.iterations.max(2) - 1) as f64;
            let ls = cfg.log_std_init + frac * (end - cfg.log_std_init);
            policy
                .log_std
                .set(&Tensor::full(ls as f32, act_dim, &dev)?)?;
        }
        // 1. Lockstep rollout of all workers with the current policy.
        let mut batches: Vec<WorkerBatch> = (0..w_n).map(|_| WorkerBatch::default()).collect();
        let (mut finished_returns, mut finished_qfi) = (Vec::new(), Vec::new());
        for _ in 0..s_n {
            let flat: Vec<f32> = obs.iter().flatten().map(|&v| v as f32).collect();
            let mean = policy
                .mean
                .forward(&Tensor::from_vec(flat, (w_n, obs_dim), &dev)?)?
                .to_dtype(DType::F64)?
                .to_vec2::<f64>()?;
            let std = policy.std()?;
            for w in 0..w_n {
                let action: Vec<f64> = mean[w]
                    .iter()
                    .zip(&std)
                    .map(|(m, s)| {
                        m + s * rand_distr::Distribution::<f64>::sample(
                            &rand_distr::StandardNormal,
                            &mut worker_rngs[w],
                        )
                    })
                    .collect();
                let step = envs[w].step(&Action::Continuous(action.clone()))?;
                let b = &mut batches[w];
                b.obs.extend(obs[w].iter().map(|&v| v as f32));
                b.next_obs
                    .extend(step.observation.iter().map(|&v| v as f32));
                b.actions.extend(action.iter().map(|&v| v as f32));
                b.rewards.push(step.reward);
                b.terminated.push(step.terminated);
                let end = step.terminated || step.truncated;
                b.episode_end.push(end);
                ep_return[w] += step.reward;
                if end {
                    finished_returns.push(ep_return[w]);
                    if let Some(q) = step.info.qfi {
                        finished_qfi.push(q);
                    }
                    ep_return[w] = 0.0;
                    obs[w] = envs[w].reset(None)?;
                } else {
                    obs[w] = step.observation;
                }
            }
            env_steps += w_n;
        }

        // 2. Old log-probabilities, values and GAE per worker.
        struct Prepared {
            obs: Tensor,
            actions: Tensor,
            old_logp: Tensor,
            advantages: Vec<f64>,
            returns: Tensor,
        }
        let mut prepared = Vec::with_capacity(w_n);
        let (mut all_adv, mut all_ret, mut all_val): (Vec<f64>, Vec<f64>, Vec<f64>) =
            (Vec::new(), Vec::new(), Vec::new());
        for b in &batches {
            let obs_t = Tensor::from_vec(b.obs.clone(), (s_n, obs_dim), &dev)?;
            let next_t = Tensor::from_vec(b.next_obs.clone(), (s_n, obs_dim), &dev)?;
            let act_t = Tensor::from_vec(b.actions.clone(), (s_n, act_dim), &dev)?;
            let old_logp = policy.dist(&obs_t)?.log_prob(&act_t)?.detach();
            let v = value
                .forward(&obs_t)?
                .squeeze(1)?
                .to_dtype(DType::F64)?
                .to_vec1::<f64>()?;
            let nv = value
                .forward(&next_t)?
                .squeeze(1)?
                .to_dtype(DType::F64)?
                .to_vec1::<f64>()?;
            let (adv, ret) = gae(
                &b.rewards,
                &v,
                &nv,
                &b.terminated,
                &b.episode_end,
                cfg.gamma,
                cfg.gae_lambda,
            );
            all_adv.extend(&adv);
            all_ret.extend(&ret);
            all_val.extend(&v);
            let returns =
                Tensor::from_vec(ret.iter().map(|&x| x as f32).collect::<Vec<_>>(), s_n, &dev)?;
            prepared.push(Prepared {
                obs: obs_t,
                actions: act_t,
                old_logp,
                advantages: adv,
                returns,
            });
        }
        let (adv_mean, adv_std) = mean_std(&all_adv);
        let adv_tensors = prepared
            .iter()
            .map(|p| {
                let a: Vec<f32> = p
                    .advantages
                    .iter()
                    .map(|&x| {
                        if cfg.normalize_advantages {
                            ((x - adv_mean) / (adv_std + 1e-8)) as f32
                        } else {
                            x as f32
                        }
                    })
                    .collect();
                Tensor::from_vec(a, s_n, &dev)
            })
            .collect::<candle_core::Result<Vec<_>>>()?;

        // 3. Epochs of worker-batch updates in a shuffled order.
        let (mut pl_sum, mut vl_sum, mut ent_sum, mut kl_sum, mut cf_sum, mut n_upd) =
            (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let mut order: Vec<usize> = (0..w_n).collect();
        for _ in 0..cfg.epochs {
            order.shuffle(&mut shuffle_rng);
            for &w in &order {
                let p = &prepared[w];
                let dist = policy.dist(&p.obs)?;
                let logp = dist.log_prob(&p.actions)?;
                let (surrogate, ratio) =
                    clipped_surrogate(&logp, &p.old_logp, &adv_tensors[w], cfg.clip)?;
                let entropy = dist.entropy()?.mean_all()?;
                let v = value.forward(&p.obs)?.squeeze(1)?;
                let value_loss = (v - &p.returns)?.sqr()?.mean_all()?;
                let loss = ((surrogate.neg()? + (&value_loss * cfg.value_coef)?)?
                    - (&entropy * cfg.entropy_coef)?)?;
                let grads = loss.backward()?;
                policy_opt.step(&grads)?;
                value_opt.step(&grads)?;
                let log_ratio = ratio.log()?;
                kl_sum += ((&ratio - 1.0)? - log_ratio)?
                    .mean_all()?
                    .to_scalar::<f32>()? as f64;
                cf_sum += (ratio - 1.0)?
                    .abs()?
                    .gt(cfg.clip)?
                    .to_dtype(DType::F32)?
                    .mean_all()?
                    .to_scalar::<f32>()? as f64;
                pl_sum -= surrogate.to_scalar::<f32>()? as f64;
                vl_sum += value_loss.to_scalar::<f32>()? as f64;
                ent_sum += entropy.to_scalar::<f32>()? as f64;
                n_upd += 1.0;
            }
        }

        // 4. Evaluation and logging.
        let (mut eval_return, mut eval_qfi) = (f64::NAN, f64::NAN);
        if (cfg.eval_every > 0 && iteration.is_multiple_of(cfg.eval_every))
            || iteration == cfg.iterations
        {
            let (r, q, _) = evaluate(&policy, eval_env, eval_seed, eval_steps)?;
            (eval_return, eval_qfi) = (r, q);
            let score = if q.is_finite() { q } else { r };
            if best.as_ref().is_none_or(|(s, ..)| score > *s) {
                best = Some((score, r, q, policy.clone_detached()?));
            }
        }
        let mean_or_nan = |x: &[f64]| {
            if x.is_empty() {
                f64::NAN
            } else {
                x.iter().sum::<f64>() / x.len() as f64
            }
        };
        let (_, ret_std) = mean_std(&all_ret);
        let resid: Vec<f64> = all_ret.iter().zip(&all_val).map(|(r, v)| r - v).collect();
        let (_, resid_std) = mean_std(&resid);
        let std = policy.std()?;
        let row = A3cPpoLogRow {
            iteration,
            env_steps,
            policy_loss: pl_sum / n_upd,
            value_loss: vl_sum / n_upd,
            entropy: ent_sum / n_upd,
            approx_kl: kl_sum / n_upd,
            clip_fraction: cf_sum / n_upd,
            explained_variance: if ret_std > 0.0 {
                1.0 - (resid_std / ret_std).powi(2)
            } else {
                f64::NAN
            },
            episodic_return: mean_or_nan(&finished_returns),
            episodic_final_qfi: mean_or_nan(&finished_qfi),
            std_mean: std.iter().sum::<f64>() / std.len() as f64,
            eval_return,
            eval_final_qfi: eval_qfi,
            steps_per_second: env_steps as f64 / start.elapsed().as_secs_f64(),
            wall_seconds: start.elapsed().as_secs_f64(),
        };
        on_log(&row);
        log.push(row);
    }
    let (_, best_eval_return, best_eval_final_qfi, policy) =
        best.expect("the last iteration always evaluates");
    Ok(A3cPpoOutcome {
        policy,
        best_eval_return,
        best_eval_final_qfi,
        env_steps,
        wall_seconds: start.elapsed().as_secs_f64(),
        log,
    })
}

/// Mean and (population) standard deviation.
fn mean_std(x: &[f64]) -> (f64, f64) {
    if x.is_empty() {
        return (0.0, 0.0);
    }
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    (
        m,
        (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n).sqrt(),
    )
}

impl GaussianPolicy {
    /// An independent copy (new variables; `Clone` shares them).
    pub fn clone_detached(&self) -> candle_core::Result<Self> {
        let mean = Mlp::new(
            self.mean.config().clone(),
            &mut crate::rng::rng(0),
            &Device::Cpu,
        )
        .map_err(|e| candle_core::Error::Msg(e.to_string()))?;
        for (dst, src) in mean.vars().iter().zip(self.mean.vars()) {
            dst.set(&src.as_tensor().copy()?)?;
        }
        Ok(Self {
            mean,
            log_std: Var::from_tensor(&self.log_std.as_tensor().copy()?)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gae_matches_hand_computation() {
        // γ = 0.5, λ = 0.5; three steps, the episode truncated after step 1 (bootstrap from
        // V(s2') = 4) and a new one terminating at step 2.
        // δ0 = 1 + 0.5·2 − 1 = 1;  δ1 = 0 + 0.5·4 − 2 = 0;  δ2 = 2 + 0 − 3 = −1.
        // A1 = δ1 = 0 (episode end), A0 = δ0 + 0.25·A1 = 1, A2 = δ2 = −1.
        let (adv, ret) = gae(
            &[1.0, 0.0, 2.0],
            &[1.0, 2.0, 3.0],
            &[2.0, 4.0, 9.0],
            &[false, false, true],
            &[false, true, true],
            0.5,
            0.5,
        );
        assert_eq!(adv, vec![1.0, 0.0, -1.0]);
        assert_eq!(ret, vec![2.0, 2.0, 2.0]);
        // λ = 1: A0 = δ0 + γ A1 with no episode end: discounted return minus V.
        let (adv, _) = gae(
            &[1.0, 1.0],
            &[0.0, 0.0],
            &[0.0, 5.0],
            &[false, false],
            &[false, true],
            0.9,
            1.0,
        );
        assert!((adv[1] - (1.0 + 0.9 * 5.0)).abs() < 1e-12);
        assert!((adv[0] - (1.0 + 0.9 * adv[1])).abs() < 1e-12);
    }

    #[test]
    fn clipped_surrogate_values_and_gradient() -> candle_core::Result<()> {
        let dev = Device::Cpu;
        // ratios e^0.3 ≈ 1.35 (A > 0: clipped at 1.12, no gradient), e^−0.3 ≈ 0.74 (A > 0:
        // unclipped, gradient r·A), e^0.05 (A < 0: unclipped), e^−0.3 (A < 0: clipped at 0.88).
        let old = Tensor::new(&[0.0f32, 0.0, 0.0, 0.0], &dev)?;
        let lp = Var::new(&[0.3f32, -0.3, 0.05, -0.3], &dev)?;
        let adv = Tensor::new(&[1.0f32, 2.0, -1.0, -1.0], &dev)?;
        let (s, ratio) = clipped_surrogate(lp.as_tensor(), &old, &adv, 0.12)?;
        let r: Vec<f64> = [0.3f64, -0.3, 0.05, -0.3].iter().map(|x| x.exp()).collect();
        let want = (1.12 + r[1] * 2.0 - r[2] - 0.88) / 4.0;
        assert!((s.to_scalar::<f32>()? as f64 - want).abs() < 1e-6);
        assert_eq!(ratio.dims(), &[4]);
        let g = s
            .backward()?
            .get(lp.as_tensor())
            .unwrap()
            .to_vec1::<f32>()?;
        let want_g = [0.0, r[1] * 2.0 / 4.0, -r[2] / 4.0, 0.0];
        for (got, want) in g.iter().zip(want_g) {
            assert!((*got as f64 - want).abs() < 1e-6, "{g:?}");
        }
        Ok(())
    }

    #[test]
    fn paper_preset_is_table_d1() {
        let c = A3cPpoConfig::paper();
        c.validate().unwrap();
        assert_eq!((c.workers, c.epochs, c.steps_per_worker), (20, 10, 50));
        assert_eq!((c.gamma, c.entropy_coef, c.clip), (0.9, 1e-3, 0.12));
        let mut bad = c.clone();
        bad.clip = 0.0;
        assert!(bad.validate().unwrap_err().to_string().contains("`clip`"));
    }

    #[test]
    fn policy_checkpoint_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("pi.safetensors");
        let p = GaussianPolicy::new(8, &[16], 3, Activation::Relu, -0.7, &mut crate::rng::rng(2))
            .unwrap();
        let w = &p.mean.vars()[2];
        w.set(&(w.as_tensor() + 0.3).unwrap()).unwrap(); // a non-trivial output layer
        p.save(&path, &BTreeMap::new()).unwrap();
        let q = GaussianPolicy::load(&path).unwrap();
        let obs = [0.5, 0.0, 0.0, 0.5, 0.1, -0.1, 0.2, 0.0];
        assert_eq!(p.mean_action(&obs).unwrap(), q.mean_action(&obs).unwrap());
        assert_eq!(p.std().unwrap(), q.std().unwrap());
    }
}
