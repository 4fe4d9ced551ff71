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
    #[error("invalid configuration for {env}: {reason}")]
    InvalidConfig { env: String, reason: String },
    /// An error of copy `index` of a [`VecEnv`] (its message includes the copy's error, so
    /// the copy's error is not also its source: a chain printed whole says it once).
    #[error("environment copy {index}: {error}")]
    InCopy { index: usize, error: Box<EnvError> },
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
    /// The environment's exact position (state, step counter, RNG), for checkpoints.
    fn snapshot(&self) -> Result<EnvSnapshot, EnvError> {
        Err(EnvError::Other(format!(
            "{} cannot be snapshotted, so a run on it cannot be resumed exactly",
            self.id()
        )))
    }
    /// Continue from a [`Env::snapshot`] of the same environment.
    fn restore(&mut self, snapshot: &EnvSnapshot) -> Result<(), EnvError> {
        Err(EnvError::Other(format!(
            "{} cannot restore the snapshot of {}",
            self.id(),
            snapshot.id
        )))
    }
}

pub mod acrobot;
pub mod cartpole;
pub mod mountain_car;
pub mod replay;
pub mod snapshot;
pub mod vec_env;

pub use acrobot::Acrobot;
pub use cartpole::CartPole;
pub use mountain_car::MountainCar;
pub use snapshot::EnvSnapshot;
pub use vec_env::{VecEnv, VecStep};

/// Environments whose internal state can be set directly, so an episode can be replayed
/// from a given start state (`qgail env replay`, the Gymnasium fixture test).
///
/// The classic-control environments implement it; the quantum sensor need not.
pub trait SetState: Env {
    /// Number of components of the internal state (not of the observation).
    fn state_dim(&self) -> usize;
    /// The current internal state in full f64 precision (empty before the first reset).
    fn state(&self) -> Vec<f64>;
    /// Start an episode from `state` (step counter 0, as after `reset`) and return its
    /// observation. The state must have [`SetState::state_dim`] finite components.
    fn set_state(&mut self, state: &[f64]) -> Result<Vec<f64>, EnvError>;
}

/// Ids accepted by [`make`] and [`make_replayable`].
pub const CLASSIC_IDS: [&str; 3] = ["CartPole-v1", "MountainCar-v0", "Acrobot-v1"];

/// A classic-control environment by its Gymnasium id, with Gymnasium's time limit.
pub fn make(id: &str) -> Result<Box<dyn Env>, EnvError> {
    make_replayable(id).map(|env| env as Box<dyn Env>)
}

/// Like [`make`], but keeping access to [`SetState`].
pub fn make_replayable(id: &str) -> Result<Box<dyn SetState>, EnvError> {
    match id {
        "CartPole-v1" => Ok(Box::new(CartPole::new())),
        "MountainCar-v0" => Ok(Box::new(MountainCar::new())),
        "Acrobot-v1" => Ok(Box::new(Acrobot::new())),
        other => Err(EnvError::UnknownEnv(
            other.to_string(),
            CLASSIC_IDS.join(", "),
        )),
    }
}

/// Check a discrete action against `n` choices; the error names the environment.
pub fn discrete_action(env: &str, action: &Action, n: usize) -> Result<usize, EnvError> {
    match action {
        Action::Discrete(a) if *a < n => Ok(*a),
        Action::Discrete(a) => Err(EnvError::InvalidAction {
            env: env.to_string(),
            reason: format!("action {a} is out of range 0..{n}"),
        }),
        Action::Continuous(v) => Err(EnvError::InvalidAction {
            env: env.to_string(),
            reason: format!(
                "expected a discrete action in 0..{n}, got a continuous vector of length {}",
                v.len()
            ),
        }),
    }
}

/// Check `action` against `space` (a discrete index in range, or a finite vector of the
/// box's dimension); the error names the environment.
pub fn check_action(env: &str, space: &Space, action: &Action) -> Result<(), EnvError> {
    match (space, action) {
        (Space::Discrete { n }, _) => discrete_action(env, action, *n).map(|_| ()),
        (Space::Box { low, .. }, Action::Continuous(v)) if v.len() != low.len() => {
            Err(EnvError::InvalidAction {
                env: env.to_string(),
                reason: format!("expected {} components, got {}", low.len(), v.len()),
            })
        }
        (Space::Box { .. }, Action::Continuous(v)) => match v.iter().position(|x| !x.is_finite()) {
            Some(i) => Err(EnvError::InvalidAction {
                env: env.to_string(),
                reason: format!("component {i} is {} (must be finite)", v[i]),
            }),
            None => Ok(()),
        },
        (Space::Box { low, .. }, Action::Discrete(a)) => Err(EnvError::InvalidAction {
            env: env.to_string(),
            reason: format!(
                "expected a continuous vector of length {}, got discrete action {a}",
                low.len()
            ),
        }),
    }
}

/// Check that `state` has `dim` finite components; the error names the environment.
pub fn check_state(env: &str, state: &[f64], dim: usize) -> Result<(), EnvError> {
    if state.len() != dim {
        return Err(EnvError::InvalidState {
            env: env.to_string(),
            reason: format!("expected {dim} components, got {}", state.len()),
        });
    }
    if let Some(i) = state.iter().position(|x| !x.is_finite()) {
        return Err(EnvError::InvalidState {
            env: env.to_string(),
            reason: format!("component {i} is {} (must be finite)", state[i]),
        });
    }
    Ok(())
}

/// Gymnasium returns float32 observations from its float64 internal state; we do the
/// same rounding so that agents see bit-identical inputs, then widen back to f64.
pub(crate) fn as_f32_obs(values: &[f64]) -> Vec<f64> {
    values.iter().map(|&x| x as f32 as f64).collect()
}

/// Episode bookkeeping shared by the classic environments: Gymnasium's `TimeLimit`
/// (truncate when the step count reaches the limit) and our rule that stepping a
/// finished episode is an error.
#[derive(Clone, Debug)]
pub(crate) struct EpisodeClock {
    pub max_steps: usize,
    pub elapsed: usize,
    pub started: bool,
    pub finished: bool,
}

impl EpisodeClock {
    pub fn new(max_steps: usize) -> Self {
        Self {
            max_steps,
            elapsed: 0,
            started: false,
            finished: false,
        }
    }

    pub fn restart(&mut self) {
        self.elapsed = 0;
        self.started = true;
        self.finished = false;
    }

    /// `state` once an episode has started, empty before (the [`SetState::state`] contract).
    pub fn visible_state(&self, state: &[f64]) -> Vec<f64> {
        if self.started {
            state.to_vec()
        } else {
            Vec::new()
        }
    }

    /// Call before a step: errors if there is no running episode.
    pub fn check_running(&self, env: &str) -> Result<(), EnvError> {
        if !self.started {
            return Err(EnvError::NotReset {
                env: env.to_string(),
            });
        }
        if self.finished {
            return Err(EnvError::EpisodeFinished {
                env: env.to_string(),
            });
        }
        Ok(())
    }

    /// Count a step; returns `truncated`.
    pub fn tick(&mut self, terminated: bool) -> bool {
        self.elapsed += 1;
        let truncated = self.elapsed >= self.max_steps;
        self.finished = terminated || truncated;
        truncated
    }
}

/// Validate a time limit given to a `with_max_episode_steps` constructor.
pub(crate) fn check_max_steps(env: &str, max_steps: usize) -> Result<usize, EnvError> {
    if max_steps == 0 {
        return Err(EnvError::InvalidConfig {
            env: env.to_string(),
            reason: "max_episode_steps must be at least 1".to_string(),
        });
    }
    Ok(max_steps)
}
