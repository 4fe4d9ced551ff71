//! qgail-core — the qgail library: quantum generative adversarial imitation learning.
//!
//! This crate is the library only; the `qgail` command line, the paper's figures
//! (`reproduce`), the noisy-device studies and every PNG live in the `qgail` binary crate
//! above it, and the Python package depends on this crate alone.
//!
//! Module map (dependencies point downwards only):
//! - [`quantum`]: batched state-vector simulator, adjoint and parameter-shift gradients,
//!   the paper's ansatz (eq 1–5) and its candle op. Knows nothing of RL.
//! - [`envs`]: Gymnasium-exact classic-control environments behind the [`envs::Env`] trait.
//! - [`noise`]: noise models for the policy circuit (depolarizing, amplitude damping, readout
//!   flips): exact density matrices and Monte-Carlo trajectories, with finite shots.
//! - [`sensor`]: Lindblad dynamics, exact QFI (eq 25–37), GRAPE and the sensor environment.
//! - [`policy`]: the [`policy::Policy`] trait, action distributions (eq 6–7, 19–20) and
//!   the classical and quantum policies.
//! - [`nn`]: MLPs, seeded initialisation, optimizers with per-group clipping.
//! - [`rl`]: PPO (once), DQN, parallel-worker PPO, evaluation episodes, experts and their
//!   demonstrations.
//! - [`gail`]: QGAIL and classical GAIL (Algorithm 1).
//! - [`tasks`]: the one registry of environments (classic control and the sensor).
//! - [`overrides`]: config files and `--set` overrides for every command.
//! - [`presets`]: the presets of `qgail train` (`configs/*.toml`), compiled in.
//! - [`limits`]: bounds on every size from a file, a key or an environment variable.
//! - [`rng`]: one seeded stream per worker index.
//! - [`output`]: every output file, atomically or straight through a special file.
//! - [`failure`]: what kind of failure an error is (bad input, a runtime failure, a
//!   divergence), told by its type.

pub mod envs;
pub mod failure;
pub mod gail;
pub mod limits;
pub mod nn;
pub mod noise;
pub mod output;
pub mod overrides;
pub mod policy;
pub mod presets;
pub mod quantum;
pub mod rl;
pub mod rng;
pub mod sensor;
pub mod tasks;
