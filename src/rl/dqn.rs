//! Deep Q-network (appendix A.1, eq A.1–A.4), the expert for MountainCar-v0.
//!
//! One file, read top to bottom, in the manner of CleanRL's `dqn.py`:
//! 1. act ε-greedily with the online network Q(s, a; θ) ([`Exploration`]);
//! 2. store `(s, a, r, s', terminated)` in the replay memory ([`ReplayBuffer`]);
//! 3. every `train_freq` steps take `gradient_steps` Adam steps on minibatches, regressing
//!    Q(s, a; θ) on the target `y = r + γ (1 − terminated) max_a' Q(s', a'; θ⁻)`
//!    ([`td_target`], eq A.2–A.3) with the Huber loss ([`huber_loss`]) instead of the
//!    square in eq A.3, and global-norm gradient clipping;
//! 4. every `target_update_interval` steps move the target network θ⁻ towards θ
//!    (`tau = 1` copies it: the "θ_{i−1} is fixed" of eq A.3);
//! 5. every `eval_every` steps run greedy episodes on a separate evaluation environment and
//!    keep the best weights seen (as rl-baselines3-zoo's evaluation callback does).
//!
//! Everything random (weights, exploration, minibatches, environment resets) derives from
//! `seed`, so a run is reproducible.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use candle_core::{Device, Tensor, Var, D};
use rand::Rng as _;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::envs::{Action, Env, EnvError, Space};
use crate::nn::{
    load_mlp_checkpoint, save_checkpoint, Activation, Adam, AdamConfig, CheckpointError, Init, Mlp,
    MlpConfig, NnError,
};
use crate::policy::{ActionDist, ParamGroup, Policy};
use crate::rl::replay::ReplayBuffer;
use crate::rng::{stream, Rng};

/// How the exploration rate ε of the ε-greedy behaviour policy evolves.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Exploration {
    /// Linear from `start` to `end` over the first `fraction` of `total_timesteps`, then
    /// constant (Stable-Baselines3 / rl-baselines3-zoo).
    Linear { start: f64, end: f64, fraction: f64 },
    /// Table D1: ε = max(end, start · decay^k) after k finished episodes
    /// (ε0 = 1, η_d = 0.9, ε_e = 0.001 in the paper).
    PerEpisode { start: f64, decay: f64, end: f64 },
}

impl Exploration {
    /// ε at environment step `step` (of `total`) after `episodes` finished episodes.
    pub fn epsilon(&self, step: usize, total: usize, episodes: usize) -> f64 {
        match *self {
            Exploration::Linear {
                start,
                end,
                fraction,
            } => {
                let horizon = fraction * total as f64;
                let progress = if horizon > 0.0 {
                    (step as f64 / horizon).min(1.0)
                } else {
                    1.0
                };
                start + (end - start) * progress
            }
            Exploration::PerEpisode { start, decay, end } => {
                (start * decay.powi(episodes.min(i32::MAX as usize) as i32)).max(end)
            }
        }
    }
}

/// Every DQN hyperparameter. Presets: [`DqnConfig::zoo`] (rl-baselines3-zoo's MountainCar-v0
/// settings) and [`DqnConfig::paper`] (table D1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DqnConfig {
    /// Environment steps to train for.
    pub total_timesteps: usize,
    /// Hidden-layer widths of the Q network (ReLU between layers, linear output).
    pub hidden: Vec<usize>,
    /// Adam learning rate (no weight decay).
    pub learning_rate: f64,
    /// Replay memory capacity in transitions.
    pub buffer_size: usize,
    /// Environment steps taken (ε-greedily) before the first gradient step.
    pub learning_starts: usize,
    /// Minibatch size of each gradient step.
    pub batch_size: usize,
    /// Discount rate γ.
    pub gamma: f64,
    /// Train every `train_freq` environment steps ...
    pub train_freq: usize,
    /// ... with this many gradient steps.
    pub gradient_steps: usize,
    /// Update the target network every this many environment steps.
    pub target_update_interval: usize,
    /// Target update θ⁻ ← τ θ + (1 − τ) θ⁻ (1 = hard copy).
    pub tau: f64,
    /// ε-greedy schedule.
    pub exploration: Exploration,
    /// Global gradient-norm clip (0 disables it).
    pub max_grad_norm: f64,
    /// Greedy evaluation every this many environment steps (0: never; keep the final weights).
    pub eval_every: usize,
    /// Episodes per greedy evaluation.
    pub eval_episodes: usize,
    /// Seed of every random choice of the run.
    pub seed: u64,
}

impl DqnConfig {
    /// rl-baselines3-zoo's DQN hyperparameters for MountainCar-v0 (about −101 there):
    /// 120k steps, 256×256 MLP, lr 4e-3, buffer 10k, batch 128, γ 0.98, train every 16 steps
    /// with 8 gradient steps, target copy every 600 steps, ε 1 → 0.07 over the first 20 %,
    /// gradient clip 10 (Stable-Baselines3's default), 1000 warm-up steps.
    pub fn zoo() -> Self {
        Self {
            total_timesteps: 120_000,
            hidden: vec![256, 256],
            learning_rate: 4e-3,
            buffer_size: 10_000,
            learning_starts: 1_000,
            batch_size: 128,
            gamma: 0.98,
            train_freq: 16,
            gradient_steps: 8,
            target_update_interval: 600,
            tau: 1.0,
            exploration: Exploration::Linear {
                start: 1.0,
                end: 0.07,
                fraction: 0.2,
            },
            max_grad_norm: 10.0,
            eval_every: 5_000,
            eval_episodes: 20,
            seed: 0,
        }
    }

    /// Table D1: batch 64, memory 10⁵, γ 0.99, 3 layers of 256 (two hidden layers), ReLU,
    /// Adam 5e-4, ε0 = 1 decaying by 0.9 per episode to 0.001. The paper does not give the
    /// training length, warm-up, train frequency or target period; we use 120k steps,
    /// 1000 warm-up steps, one gradient step per environment step and a target copy every
    /// 500 steps.
    pub fn paper() -> Self {
        Self {
            total_timesteps: 120_000,
            hidden: vec![256, 256],
            learning_rate: 5e-4,
            buffer_size: 100_000,
            learning_starts: 1_000,
            batch_size: 64,
            gamma: 0.99,
            train_freq: 1,
            gradient_steps: 1,
            target_update_interval: 500,
            tau: 1.0,
            exploration: Exploration::PerEpisode {
                start: 1.0,
                decay: 0.9,
                end: 0.001,
            },
            max_grad_norm: 10.0,
            eval_every: 5_000,
            eval_episodes: 20,
            seed: 0,
        }
    }

    /// A preset by name: `zoo` or `paper`.
    pub fn preset(name: &str) -> Result<Self, DqnError> {
        match name {
            "zoo" => Ok(Self::zoo()),
            "paper" => Ok(Self::paper()),
            other => Err(DqnError::Config {
                field: "preset".into(),
                reason: format!("unknown DQN preset `{other}` (known: zoo, paper)"),
            }),
        }
    }

    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), DqnError> {
        let bad = |field: &str, reason: &str| {
            Err(DqnError::Config {
                field: field.into(),
                reason: reason.into(),
            })
        };
        let positive = [
            ("total_timesteps", self.total_timesteps),
            ("buffer_size", self.buffer_size),
            ("batch_size", self.batch_size),
            ("train_freq", self.train_freq),
            ("target_update_interval", self.target_update_interval),
        ];
        for (field, v) in positive {
            if v == 0 {
                return bad(field, "must be at least 1");
            }
        }
        if self.hidden.contains(&0) {
            return bad("hidden", "every layer width must be at least 1");
        }
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return bad("learning_rate", "must be a positive number");
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return bad("gamma", "must lie in [0, 1]");
        }
        if !(self.tau > 0.0 && self.tau <= 1.0) {
            return bad("tau", "must lie in (0, 1]");
        }
        if self.max_grad_norm.is_nan() || self.max_grad_norm < 0.0 {
            return bad("max_grad_norm", "must be 0 (off) or positive");
        }
        if self.eval_every > 0 && self.eval_episodes == 0 {
            return bad("eval_episodes", "must be at least 1 when eval_every > 0");
        }
        let unit = |x: f64| (0.0..=1.0).contains(&x);
        match self.exploration {
            Exploration::Linear {
                start,
                end,
                fraction,
            } => {
                if !(unit(start) && unit(end) && unit(fraction)) {
                    return bad("exploration", "start, end and fraction must lie in [0, 1]");
                }
            }
            Exploration::PerEpisode { start, decay, end } => {
                if !(unit(start) && unit(decay) && unit(end)) {
                    return bad("exploration", "start, decay and end must lie in [0, 1]");
                }
            }
        }
        Ok(())
    }
}

/// What can go wrong in a DQN run.
#[derive(Debug, Error)]
pub enum DqnError {
    #[error("DQN config field `{field}`: {reason}")]
    Config { field: String, reason: String },
    #[error("DQN needs {what}, but {env} has {got}")]
    Space {
        env: String,
        what: String,
        got: String,
    },
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error(transparent)]
    Network(#[from] NnError),
    #[error("tensor error: {0}")]
    Tensor(#[from] candle_core::Error),
}

/// The Q network Q(s, ·; θ): a [`crate::nn::Mlp`] with ReLU hidden layers and one linear
/// output per action, initialised with PyTorch's `nn.Linear` default (as Stable-Baselines3's
/// DQN is). Saved as a safetensors checkpoint with tensors `q.layer{i}.weight|bias` and
/// metadata `algo = dqn`, `mlp = <MlpConfig as JSON>`.
#[derive(Clone, Debug)]
pub struct QNetwork {
    mlp: Mlp,
}

impl QNetwork {
    /// A freshly initialised network `obs_dim → hidden… → n_actions`.
    pub fn new(
        obs_dim: usize,
        hidden: &[usize],
        n_actions: usize,
        rng: &mut Rng,
    ) -> Result<Self, NnError> {
        let cfg = MlpConfig::new(obs_dim, hidden, n_actions)
            .with_activation(Activation::Relu)
            .with_init(Init::TorchDefault, Init::TorchDefault);
        Ok(Self {
            mlp: Mlp::new(cfg, rng, &Device::Cpu)?,
        })
    }

    /// Q values `[B, n_actions]` for observations `[B, obs_dim]` (f32).
    pub fn forward(&self, obs: &Tensor) -> candle_core::Result<Tensor> {
        self.mlp.forward(obs)
    }

    /// Q values of one observation.
    pub fn q_values(&self, obs: &[f64]) -> candle_core::Result<Vec<f32>> {
        let x: Vec<f32> = obs.iter().map(|&v| v as f32).collect();
        let x = Tensor::from_vec(x, (1, obs.len()), &Device::Cpu)?;
        self.forward(&x)?.squeeze(0)?.to_vec1::<f32>()
    }

    /// argmax_a Q(obs, a): the greedy (expert) action.
    pub fn greedy_action(&self, obs: &[f64]) -> candle_core::Result<usize> {
        Ok(argmax(&self.q_values(obs)?))
    }

    /// Number of actions (output width).
    pub fn n_actions(&self) -> usize {
        self.mlp.config().output
    }

    /// Observation width (input width).
    pub fn obs_dim(&self) -> usize {
        self.mlp.config().input
    }

    /// The trainable variables, layer by layer (weight, bias).
    pub fn vars(&self) -> Vec<Var> {
        self.mlp.vars()
    }

    /// An independent copy (new variables holding the same values; `Clone` shares them).
    pub fn clone_detached(&self) -> candle_core::Result<Self> {
        let layers = self
            .mlp
            .vars()
            .iter()
            .map(|v| Var::from_tensor(&v.as_tensor().copy()?))
            .collect::<candle_core::Result<Vec<_>>>()?;
        let mut rng = crate::rng::rng(0);
        let mlp = Mlp::new(self.mlp.config().clone(), &mut rng, &Device::Cpu)
            .map_err(|e| candle_core::Error::Msg(e.to_string()))?;
        for (dst, src) in mlp.vars().iter().zip(&layers) {
            dst.set(src.as_tensor())?;
        }
        Ok(Self { mlp })
    }

    /// θ⁻ ← τ θ + (1 − τ) θ⁻ with θ taken from `online` (τ = 1 copies it).
    pub fn soft_update_from(&self, online: &QNetwork, tau: f64) -> candle_core::Result<()> {
        for (mine, theirs) in self.vars().iter().zip(online.vars()) {
            let new = if tau >= 1.0 {
                theirs.as_tensor().copy()?
            } else {
                ((theirs.as_tensor() * tau)? + (mine.as_tensor() * (1.0 - tau))?)?
            };
            mine.set(&new)?;
        }
        Ok(())
    }

    /// Checkpoint entries: tensors `q.layer{i}.weight|bias` and the metadata `algo = dqn`,
    /// `mlp = <MlpConfig JSON>` that [`QNetwork::load`] needs.
    pub fn checkpoint_entries(&self) -> (Vec<(String, Var)>, BTreeMap<String, String>) {
        let meta = BTreeMap::from([
            ("algo".to_string(), "dqn".to_string()),
            (
                "mlp".to_string(),
                serde_json::to_string(self.mlp.config()).expect("MlpConfig serialises"),
            ),
        ]);
        (self.mlp.named_vars("q."), meta)
    }

    /// Save atomically to a safetensors file, with `extra` metadata (e.g. env id, seed).
    pub fn save(
        &self,
        path: &Path,
        extra: &BTreeMap<String, String>,
    ) -> Result<(), CheckpointError> {
        let (vars, mut meta) = self.checkpoint_entries();
        meta.extend(extra.iter().map(|(k, v)| (k.clone(), v.clone())));
        save_checkpoint(path, &vars, &meta)
    }

    /// Load a network written by [`QNetwork::save`].
    pub fn load(path: &Path) -> Result<Self, CheckpointError> {
        let (ckpt, cfg) = load_mlp_checkpoint(path, "dqn", "a DQN Q network", &Device::Cpu)?;
        let format = |reason: String| CheckpointError::Format {
            path: path.to_path_buf(),
            reason,
        };
        let mlp = Mlp::new(cfg, &mut crate::rng::rng(0), &Device::Cpu)
            .map_err(|e| format(e.to_string()))?;
        ckpt.restore(&mlp.named_vars("q."))?;
        Ok(Self { mlp })
    }
}

/// As a [`Policy`], the Q network is a categorical distribution with the Q values as logits:
/// its [`ActionDist::mode`] is the greedy DQN action (what the expert records), while
/// sampling from it would be Boltzmann exploration at temperature 1, not ε-greedy.
impl Policy for QNetwork {
    fn dist(&self, obs: &Tensor) -> candle_core::Result<ActionDist> {
        Ok(ActionDist::Categorical {
            logits: self.forward(obs)?,
        })
    }

    fn param_groups(&self) -> Vec<ParamGroup> {
        vec![ParamGroup::new("q", self.vars())]
    }
}

/// The TD target `y = r + γ (1 − terminated) max_a' Q(s', a'; θ⁻)` (eq A.2–A.3), from
/// `rewards`, `terminated` (1 or 0) and `next_q_max` (all `[B]`).
pub fn td_target(
    rewards: &Tensor,
    terminated: &Tensor,
    next_q_max: &Tensor,
    gamma: f64,
) -> candle_core::Result<Tensor> {
    let not_done = terminated.affine(-1.0, 1.0)?;
    rewards + (next_q_max * not_done)?.affine(gamma, 0.0)?
}

/// Mean Huber (smooth-L1, δ = 1) loss of `pred − target`: ½d² for |d| ≤ 1, |d| − ½ beyond.
pub fn huber_loss(pred: &Tensor, target: &Tensor) -> candle_core::Result<Tensor> {
    let abs = (pred - target)?.abs()?;
    let quad = abs.clamp(0.0, 1.0)?;
    let per = ((quad.sqr()? * 0.5)? + (abs - &quad)?)?;
    per.mean_all()
}

/// One row of the training log, written at every evaluation.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DqnLogRow {
    pub step: usize,
    pub episodes: usize,
    pub epsilon: f64,
    /// Mean Huber loss over the gradient steps since the previous row.
    pub loss: f64,
    /// Mean Q(s, a) of the trained minibatches since the previous row.
    pub q_mean: f64,
    /// Mean undiscounted return of the training episodes finished since the previous row.
    pub train_return: f64,
    /// Mean return of the greedy evaluation episodes.
    pub eval_return: f64,
    pub steps_per_second: f64,
    /// Seconds since training started.
    pub wall_seconds: f64,
}

/// The result of [`train`].
pub struct DqnOutcome {
    /// The Q network with the best evaluation return (the final one if `eval_every = 0`).
    pub q_net: QNetwork,
    /// Evaluation return of `q_net` (NaN without evaluation).
    pub best_eval_return: f64,
    pub env_steps: usize,
    pub episodes: usize,
    pub gradient_steps: usize,
    pub wall_seconds: f64,
    pub log: Vec<DqnLogRow>,
}

/// Greedy episodes of `q_net` on `env`, episode `i` reset with seed `seed + i`; mean return.
pub fn evaluate(
    q_net: &QNetwork,
    env: &mut dyn Env,
    episodes: usize,
    seed: u64,
) -> Result<f64, DqnError> {
    let mut total = 0.0;
    for i in 0..episodes {
        let mut obs = env.reset(Some(seed.wrapping_add(i as u64)))?;
        loop {
            let step = env.step(&Action::Discrete(q_net.greedy_action(&obs)?))?;
            total += step.reward;
            if step.terminated || step.truncated {
                break;
            }
            obs = step.observation;
        }
    }
    Ok(total / episodes as f64)
}

/// Train a DQN on `env` (discrete actions, box observations); greedy evaluations run on
/// `eval_env` with seeds `seed + 1_000_000 + i`. `on_log` sees each log row as it is made.
pub fn train(
    cfg: &DqnConfig,
    env: &mut dyn Env,
    eval_env: &mut dyn Env,
    mut on_log: impl FnMut(&DqnLogRow),
) -> Result<DqnOutcome, DqnError> {
    cfg.validate()?;
    let n_actions = match env.action_space() {
        Space::Discrete { n } => n,
        other => {
            return Err(DqnError::Space {
                env: env.id().into(),
                what: "a discrete action space".into(),
                got: format!("{other:?}"),
            })
        }
    };
    let obs_dim = env.observation_space().dim();
    let dev = Device::Cpu;
    let mut init_rng = stream(cfg.seed, 0);
    let mut explore_rng = stream(cfg.seed, 1);
    let mut sample_rng = stream(cfg.seed, 2);
    let eval_seed = cfg.seed.wrapping_add(1_000_000);

    let q_net = QNetwork::new(obs_dim, &cfg.hidden, n_actions, &mut init_rng)?;
    let target_net = q_net.clone_detached()?;
    let clip = (cfg.max_grad_norm > 0.0).then_some(cfg.max_grad_norm);
    let mut opt = Adam::new(
        "q",
        q_net.vars(),
        AdamConfig::new(cfg.learning_rate).with_max_grad_norm(clip),
    )
    .map_err(|e| DqnError::Config {
        field: "learning_rate".into(),
        reason: e.to_string(),
    })?;
    let mut buffer =
        ReplayBuffer::new(cfg.buffer_size, obs_dim).map_err(|reason| DqnError::Config {
            field: "buffer_size".into(),
            reason,
        })?;

    let start = Instant::now();
    let mut best: Option<(f64, QNetwork)> = None;
    let mut log = Vec::new();
    let (mut episodes, mut grad_steps) = (0usize, 0usize);
    let (mut loss_sum, mut q_sum, mut loss_n) = (0.0, 0.0, 0usize);
    let (mut ret_sum, mut ret_n, mut ep_return) = (0.0, 0usize, 0.0);
    let mut obs = env.reset(Some(cfg.seed))?;

    for step in 0..cfg.total_timesteps {
        // 1. ε-greedy action.
        let epsilon = cfg.exploration.epsilon(step, cfg.total_timesteps, episodes);
        let action = if explore_rng.random::<f64>() < epsilon {
            explore_rng.random_range(0..n_actions)
        } else {
            q_net.greedy_action(&obs)?
        };
        let out = env.step(&Action::Discrete(action))?;

        // 2. Store the transition; bootstrap through truncation, not through termination.
        buffer.push(&obs, action, out.reward, &out.observation, out.terminated);
        ep_return += out.reward;
        if out.terminated || out.truncated {
            episodes += 1;
            ret_sum += ep_return;
            ret_n += 1;
            ep_return = 0.0;
            obs = env.reset(None)?;
        } else {
            obs = out.observation;
        }

        let n = step + 1;
        // 3. Gradient steps on replayed minibatches.
        if n > cfg.learning_starts && n.is_multiple_of(cfg.train_freq) {
            for _ in 0..cfg.gradient_steps {
                let b = buffer.sample(cfg.batch_size, &mut sample_rng);
                let bs = b.size;
                let obs_t = Tensor::from_vec(b.obs, (bs, obs_dim), &dev)?;
                let next_t = Tensor::from_vec(b.next_obs, (bs, obs_dim), &dev)?;
                let act_t = Tensor::from_vec(b.actions, (bs, 1), &dev)?;
                let rew_t = Tensor::from_vec(b.rewards, bs, &dev)?;
                let term_t = Tensor::from_vec(b.terminated, bs, &dev)?;
                let next_q_max = target_net.forward(&next_t)?.max(D::Minus1)?.detach();
                let y = td_target(&rew_t, &term_t, &next_q_max, cfg.gamma)?;
                let q_sa = q_net.forward(&obs_t)?.gather(&act_t, 1)?.squeeze(1)?;
                let loss = huber_loss(&q_sa, &y)?;
                opt.step(&loss.backward()?)?;
                grad_steps += 1;
                loss_sum += loss.to_scalar::<f32>()? as f64;
                q_sum += q_sa.mean_all()?.to_scalar::<f32>()? as f64;
                loss_n += 1;
            }
        }
        // 4. Target network.
        if n.is_multiple_of(cfg.target_update_interval) {
            target_net.soft_update_from(&q_net, cfg.tau)?;
        }
        // 5. Evaluation and logging.
        let last = n == cfg.total_timesteps;
        if cfg.eval_every > 0 && (n.is_multiple_of(cfg.eval_every) || last) {
            let eval_return = evaluate(&q_net, eval_env, cfg.eval_episodes, eval_seed)?;
            if best.as_ref().is_none_or(|(r, _)| eval_return > *r) {
                best = Some((eval_return, q_net.clone_detached()?));
            }
            let mean = |s: f64, k: usize| if k > 0 { s / k as f64 } else { f64::NAN };
            let row = DqnLogRow {
                step: n,
                episodes,
                epsilon,
                loss: mean(loss_sum, loss_n),
                q_mean: mean(q_sum, loss_n),
                train_return: mean(ret_sum, ret_n),
                eval_return,
                steps_per_second: n as f64 / start.elapsed().as_secs_f64(),
                wall_seconds: start.elapsed().as_secs_f64(),
            };
            on_log(&row);
            log.push(row);
            (loss_sum, q_sum, loss_n, ret_sum, ret_n) = (0.0, 0.0, 0, 0.0, 0);
        }
    }
    let (best_eval_return, q_net) = match best {
        Some((r, net)) => (r, net),
        None => (f64::NAN, q_net),
    };
    Ok(DqnOutcome {
        q_net,
        best_eval_return,
        env_steps: cfg.total_timesteps,
        episodes,
        gradient_steps: grad_steps,
        wall_seconds: start.elapsed().as_secs_f64(),
        log,
    })
}

/// Seeded helper for tests and callers that need an ε-greedy draw outside [`train`].
pub fn epsilon_greedy(q_values: &[f32], epsilon: f64, rng: &mut Rng) -> usize {
    if rng.random::<f64>() < epsilon {
        rng.random_range(0..q_values.len())
    } else {
        argmax(q_values)
    }
}

/// Index of the largest entry (the first one on ties).
pub fn argmax(x: &[f32]) -> usize {
    let mut best = 0;
    for (i, v) in x.iter().enumerate() {
        if *v > x[best] {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn td_target_matches_hand_computation() -> candle_core::Result<()> {
        // y = r + γ (1 − d) max Q': 1 + 0.9·2 = 2.8; −1 + 0 (terminated); 0.5 + 0.9·(−3) = −2.2.
        let dev = Device::Cpu;
        let r = Tensor::new(&[1.0f32, -1.0, 0.5], &dev)?;
        let d = Tensor::new(&[0.0f32, 1.0, 0.0], &dev)?;
        let next_q =
            Tensor::new(&[[2.0f32, -1.0], [5.0, 7.0], [-3.0, -4.0]], &dev)?.max(D::Minus1)?;
        let y = td_target(&r, &d, &next_q, 0.9)?.to_vec1::<f32>()?;
        for (got, want) in y.iter().zip([2.8f32, -1.0, -2.2]) {
            assert!((got - want).abs() < 1e-6, "{got} vs {want}");
        }
        Ok(())
    }

    #[test]
    fn huber_is_quadratic_then_linear() -> candle_core::Result<()> {
        let dev = Device::Cpu;
        let p = Var::new(&[0.5f32, 3.0, -2.0], &dev)?;
        let t = Tensor::new(&[0.0f32, 0.0, 0.0], &dev)?;
        let l = huber_loss(p.as_tensor(), &t)?;
        // (0.125 + 2.5 + 1.5) / 3
        assert!((l.to_scalar::<f32>()? - 4.125 / 3.0).abs() < 1e-6);
        let g = l.backward()?.get(p.as_tensor()).unwrap().to_vec1::<f32>()?;
        for (got, want) in g.iter().zip([0.5f32 / 3.0, 1.0 / 3.0, -1.0 / 3.0]) {
            assert!((got - want).abs() < 1e-6);
        }
        Ok(())
    }

    #[test]
    fn linear_schedule_reaches_end_at_fraction() {
        let e = Exploration::Linear {
            start: 1.0,
            end: 0.07,
            fraction: 0.2,
        };
        assert_eq!(e.epsilon(0, 1000, 0), 1.0);
        assert!((e.epsilon(100, 1000, 0) - 0.535).abs() < 1e-12);
        assert!((e.epsilon(200, 1000, 3) - 0.07).abs() < 1e-12);
        assert!((e.epsilon(900, 1000, 9) - 0.07).abs() < 1e-12);
    }

    #[test]
    fn table_d1_schedule_decays_per_episode() {
        let e = DqnConfig::paper().exploration;
        assert_eq!(e.epsilon(12345, 100, 0), 1.0);
        assert!((e.epsilon(0, 100, 1) - 0.9).abs() < 1e-12);
        assert!((e.epsilon(0, 100, 10) - 0.9f64.powi(10)).abs() < 1e-12);
        // 0.9^66 ≈ 9.6e-4 < 0.001: the floor holds from episode 66 on.
        assert!((e.epsilon(0, 100, 65) - 0.9f64.powi(65)).abs() < 1e-15);
        assert_eq!(e.epsilon(0, 100, 66), 0.001);
        assert_eq!(e.epsilon(0, 100, 10_000), 0.001);
    }

    #[test]
    fn epsilon_greedy_is_seeded_and_greedy_at_zero() {
        let q = [0.1f32, 0.7, -0.3];
        let mut rng = crate::rng::rng(0);
        assert!((0..100).all(|_| epsilon_greedy(&q, 0.0, &mut rng) == 1));
        let a: Vec<usize> = (0..50).map(|_| epsilon_greedy(&q, 1.0, &mut rng)).collect();
        let mut rng2 = crate::rng::rng(0);
        let _: Vec<usize> = (0..100)
            .map(|_| epsilon_greedy(&q, 0.0, &mut rng2))
            .collect();
        let b: Vec<usize> = (0..50)
            .map(|_| epsilon_greedy(&q, 1.0, &mut rng2))
            .collect();
        assert_eq!(a, b);
        assert!(a.contains(&0) && a.contains(&2));
    }

    #[test]
    fn target_copy_is_independent_and_soft_update_mixes() -> candle_core::Result<()> {
        let mut rng = crate::rng::rng(1);
        let online = QNetwork::new(3, &[8], 2, &mut rng).unwrap();
        let target = online.clone_detached()?;
        let obs = [0.1, -0.2, 0.3];
        assert_eq!(online.q_values(&obs)?, target.q_values(&obs)?);
        let w = &online.vars()[0];
        w.set(&(w.as_tensor() + 1.0)?)?;
        assert_ne!(online.q_values(&obs)?, target.q_values(&obs)?);
        let before = target.vars()[0].as_tensor().to_vec2::<f32>()?;
        target.soft_update_from(&online, 0.25)?;
        let after = target.vars()[0].as_tensor().to_vec2::<f32>()?;
        // θ⁻ ← 0.25 (θ⁻ + 1) + 0.75 θ⁻ = θ⁻ + 0.25.
        assert!((after[0][0] - before[0][0] - 0.25).abs() < 1e-6);
        target.soft_update_from(&online, 1.0)?;
        assert_eq!(online.q_values(&obs)?, target.q_values(&obs)?);
        Ok(())
    }

    #[test]
    fn policy_mode_is_the_greedy_action() -> candle_core::Result<()> {
        let net = QNetwork::new(2, &[8], 3, &mut crate::rng::rng(5)).unwrap();
        let rows = [[-0.5f32, 0.01], [0.2, -0.03], [-1.0, 0.0]];
        let obs = Tensor::new(&rows, &Device::Cpu)?;
        let modes = net.dist(&obs)?.mode()?;
        for (row, mode) in rows.iter().zip(modes) {
            let greedy = net.greedy_action(&[row[0] as f64, row[1] as f64])?;
            assert_eq!(mode, Action::Discrete(greedy));
        }
        assert_eq!(net.num_params(), (2 * 8 + 8) + (8 * 3 + 3));
        Ok(())
    }

    #[test]
    fn checkpoint_round_trip_and_wrong_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("q.safetensors");
        let net = QNetwork::new(2, &[16, 16], 3, &mut crate::rng::rng(4)).unwrap();
        let meta = BTreeMap::from([("env".to_string(), "MountainCar-v0".to_string())]);
        net.save(&path, &meta).unwrap();
        let back = QNetwork::load(&path).unwrap();
        let obs = [-0.5, 0.01];
        assert_eq!(net.q_values(&obs).unwrap(), back.q_values(&obs).unwrap());
        assert_eq!((back.obs_dim(), back.n_actions()), (2, 3));
        std::fs::write(&path, b"not a checkpoint").unwrap();
        assert!(QNetwork::load(&path)
            .unwrap_err()
            .to_string()
            .contains("not a valid safetensors"));
    }

    #[test]
    fn presets_validate_and_bad_fields_are_named() {
        DqnConfig::zoo().validate().unwrap();
        DqnConfig::paper().validate().unwrap();
        let mut c = DqnConfig::zoo();
        c.gamma = 1.5;
        assert!(c.validate().unwrap_err().to_string().contains("`gamma`"));
        let mut c = DqnConfig::zoo();
        c.batch_size = 0;
        assert!(c
            .validate()
            .unwrap_err()
            .to_string()
            .contains("`batch_size`"));
        assert!(DqnConfig::preset("nope")
            .unwrap_err()
            .to_string()
            .contains("zoo, paper"));
    }
}
