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

pub mod network;
pub mod train;

use serde::{Deserialize, Serialize};

use crate::rl::RlError;

pub use network::QNetwork;
pub use train::{argmax, epsilon_greedy, huber_loss, td_target, train, DqnLogRow, DqnOutcome};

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
    pub fn preset(name: &str) -> Result<Self, RlError> {
        match name {
            "zoo" => Ok(Self::zoo()),
            "paper" => Ok(Self::paper()),
            other => Err(RlError::config(
                "preset",
                format!("unknown DQN preset `{other}` (known: zoo, paper)"),
            )),
        }
    }

    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), RlError> {
        let bad = |field: &str, reason: &str| Err(RlError::config(field, reason));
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

#[cfg(test)]
mod tests {
    use super::*;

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
