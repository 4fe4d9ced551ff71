//! Environments in the spirit of Gymnasium's API.
//!
//! An environment knows nothing of policies: it takes an [`Action`], returns a [`Step`].
//! Every environment in qgail (the classic-control tasks and the quantum sensor)
//! implements [`Env`], so rollouts, experts and GAIL are written once.

use thiserror::Error;

/// The shape of observations or actions.
#[derive(Clone, Debug, PartialEq)]
pub enum Space {
    /// `n` discrete choices `0..n`.
    Discrete { n: usize },
    /// A box `low[i] <= x[i] <= high[i]` (bounds may be infinite).
    Box { low: Vec<f64>, high: Vec<f64> },
}

impl Space {
    /// Number of components: `n` one-hot entries for a discrete space, the box dimension otherwise.
    pub fn dim(&self) -> usize {
        match self {
            Space::Discrete { n } => *n,
            Space::Box { low, .. } => low.len(),
        }
    }
}

/// An action handed to [`Env::step`].
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    Discrete(usize),
    Continuous(Vec<f64>),
}

/// What one call to [`Env::step`] returns (Gymnasium's `obs, reward, terminated, truncated, info`).
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    pub observation: Vec<f64>,
    pub reward: f64,
    /// The episode reached a terminal state of the MDP (no bootstrapping past it).
    pub terminated: bool,
    /// The episode was cut by the time limit (bootstrap from `observation`).
    pub truncated: bool,
    /// Extra per-step information (e.g. the quantum Fisher information of the sensor).
    pub info: StepInfo,
}

/// Optional per-step information.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepInfo {
    /// Quantum Fisher information after the step (quantum sensor only).
    pub qfi: Option<f64>,
}

/// Errors an environment reports; each message names what to fix.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum EnvError {
    #[error("unknown environment id `{0}` (known: {1})")]
    UnknownEnv(String, String),
    #[error("invalid action for {env}: {reason}")]
    InvalidAction { env: String, reason: String },
    #[error("invalid state for {env}: {reason}")]
    InvalidState { env: String, reason: String },
    #[error("{env}: step called on a finished episode; call reset first")]
    EpisodeFinished { env: String },
    #[error("{env}: step called before reset")]
    NotReset { env: String },
    #[error("{0}")]
    Other(String),
}

/// A Gymnasium-style episodic environment.
pub trait Env: Send {
    /// Gymnasium id, e.g. `CartPole-v1`.
    fn id(&self) -> &str;
    /// Space of observations returned by `reset` and `step`.
    fn observation_space(&self) -> Space;
    /// Space of valid actions.
    fn action_space(&self) -> Space;
    /// Start a new episode. With `Some(seed)` the environment's RNG is reseeded first;
    /// with `None` it continues its current stream.
    fn reset(&mut self, seed: Option<u64>) -> Result<Vec<f64>, EnvError>;
    /// Advance one step.
    fn step(&mut self, action: &Action) -> Result<Step, EnvError>;
}
