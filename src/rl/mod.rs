//! Classical reinforcement learning: PPO, DQN, parallel-worker PPO, expert demonstrations.
//!
//! PPO is split into pieces that (Q)GAIL reuses unchanged (issue 6):
//! [`rollout::RolloutCollector::collect`] samples a rollout with any `&dyn Policy` (the
//! quantum policy included) → the caller may replace [`rollout::Rollout::rewards`] (GAIL's
//! discriminator reward) → [`gae::gae`] → [`ppo::update`] over parameter groups with their
//! own optimizers, returning the logged statistics. [`ppo::train`] is the classical loop.

pub mod a3c_ppo;
pub mod critic;
pub mod demos;
pub mod dqn;
pub mod episodes;
pub mod gae;
pub mod ppo;
pub mod replay;
pub mod rollout;

use thiserror::Error;

/// Errors of the RL algorithms; each names what to fix.
#[derive(Debug, Error)]
pub enum RlError {
    #[error("invalid hyperparameter `{field}`: {reason}")]
    Config { field: String, reason: String },
    #[error(transparent)]
    Env(#[from] crate::envs::EnvError),
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
    #[error(transparent)]
    Nn(#[from] crate::nn::NnError),
    #[error(transparent)]
    Optim(#[from] crate::nn::OptimError),
    #[error(
        "non-finite {what} at iteration {iteration}; lower the learning rate or enable clipping"
    )]
    NonFinite { what: String, iteration: usize },
}

impl RlError {
    pub fn config(field: &str, reason: impl Into<String>) -> Self {
        RlError::Config {
            field: field.to_string(),
            reason: reason.into(),
        }
    }
}
