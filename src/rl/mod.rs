//! Classical reinforcement learning: PPO (once, reused by every algorithm built on it), DQN,
//! parallel-worker PPO, evaluation episodes, and the experts that record demonstrations.
//!
//! - [`ppo`]: rollout → GAE → the one clipped update; the classical PPO loop.
//! - [`a3c_ppo`]: synchronous parallel workers on top of [`ppo`] (the sensor expert).
//! - [`dqn`]: deep Q-learning with a replay memory (the MountainCar expert).
//! - [`critic`]: the value network of eq 8.
//! - [`episodes`]: whole episodes of a fixed policy (evaluation, recording).
//! - [`demos`]: the expert demonstrations file (`.npz`).
//! - [`experts`]: training an expert of any kind and recording its demonstrations.

pub mod a3c_ppo;
pub mod critic;
pub mod demos;
pub mod dqn;
pub mod episodes;
pub mod experts;
pub mod ppo;
pub mod replay;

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
    /// A loss or gradient became NaN or infinite; nothing was stepped with it.
    #[error("non-finite {what}")]
    NonFinite { what: String },
    /// [`RlError::NonFinite`] with the iteration and the likely causes.
    #[error(
        "training diverged at iteration {iteration}: non-finite {what}; likely causes: {hint}"
    )]
    Diverged {
        iteration: usize,
        what: String,
        hint: String,
    },
}

impl RlError {
    pub fn config(field: &str, reason: impl Into<String>) -> Self {
        RlError::Config {
            field: field.to_string(),
            reason: reason.into(),
        }
    }

    /// Turn a [`RlError::NonFinite`] into a [`RlError::Diverged`] at `iteration` with the
    /// likely causes `hint`; other errors pass through.
    pub fn at_iteration(self, iteration: usize, hint: &str) -> Self {
        match self {
            RlError::NonFinite { what } => RlError::Diverged {
                iteration,
                what,
                hint: hint.to_string(),
            },
            other => other,
        }
    }
}
