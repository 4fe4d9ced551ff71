//! qgail — quantum generative adversarial imitation learning.
//!
//! Module map (dependencies point downwards only):
//! - [`quantum`]: batched state-vector simulator, adjoint and parameter-shift gradients,
//!   the paper's ansatz (eq 1–5) and its candle op. Knows nothing of RL.
//! - [`envs`]: Gymnasium-exact classic-control environments behind the [`envs::Env`] trait.
//! - [`sensor`]: Lindblad dynamics, exact QFI (eq 25–37), GRAPE and the sensor environment.
//! - [`policy`]: the [`policy::Policy`] trait, action distributions (eq 6–7, 19–20) and
//!   the classical and quantum policies.
//! - [`nn`]: MLPs, seeded initialisation, optimizers with per-group clipping.
//! - [`rl`]: PPO, DQN, parallel-worker PPO, expert demonstrations.
//! - [`gail`]: QGAIL and classical GAIL (Algorithm 1).
//! - [`cli`]: the `qgail` command line.

pub mod cli;
pub mod envs;
pub mod gail;
pub mod limits;
pub mod nn;
pub mod policy;
pub mod quantum;
pub mod rl;
pub mod rng;
pub mod sensor;
pub mod tasks;
