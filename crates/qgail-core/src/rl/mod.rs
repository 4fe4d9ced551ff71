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
    #[error("non-finite {site}")]
    NonFinite { site: NonFinite },
    /// [`RlError::NonFinite`] with the iteration and the likely causes.
    #[error(
        "training diverged at iteration {iteration}: non-finite {site}; likely causes: {hint}"
    )]
    Diverged {
        iteration: usize,
        site: NonFinite,
        hint: String,
    },
}

/// Where a value became NaN or infinite.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum NonFinite {
    /// The critic's values or the advantages computed from them.
    ValueEstimate,
    PolicyLoss,
    ValueLoss,
    Entropy,
    /// The gradient of an optimizer's parameter group.
    Gradient {
        group: String,
    },
    /// A parameter of the group after a step.
    Parameter {
        group: String,
    },
    DiscriminatorLoss,
    /// The gradient of the discriminator (its optimizer's one group, `disc`).
    DiscriminatorGradient,
    /// DQN's Huber loss.
    QLoss,
    /// The gradient of DQN's Q network.
    QGradient,
}

impl NonFinite {
    /// The parameter group it concerns, if any.
    pub fn group(&self) -> Option<&str> {
        match self {
            Self::Gradient { group } | Self::Parameter { group } => Some(group),
            Self::DiscriminatorGradient => Some("disc"),
            _ => None,
        }
    }
}

impl std::fmt::Display for NonFinite {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::ValueEstimate => f.write_str("value estimate (advantages from the critic)"),
            Self::PolicyLoss => f.write_str("policy loss"),
            Self::ValueLoss => f.write_str("value loss"),
            Self::Entropy => f.write_str("entropy"),
            Self::Gradient { group } => write!(f, "gradient of parameter group `{group}`"),
            Self::Parameter { group } => write!(f, "parameter in group `{group}`"),
            Self::DiscriminatorLoss => f.write_str("discriminator loss"),
            Self::DiscriminatorGradient => {
                f.write_str("gradient of the discriminator (group `disc`)")
            }
            Self::QLoss => f.write_str("Huber loss"),
            Self::QGradient => f.write_str("gradient of the Q network"),
        }
    }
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
            RlError::NonFinite { site } => RlError::Diverged {
                iteration,
                site,
                hint: hint.to_string(),
            },
            other => other,
        }
    }
}
