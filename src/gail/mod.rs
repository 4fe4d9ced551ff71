//! QGAIL and classical GAIL (Algorithm 1).
//!
//! - [`config`]: the TOML preset schema and `--set` overrides (checked in `overrides`).
//! - [`bc`]: the optional behaviour-cloning warm start of the policy.
//! - [`evaluate`]: evaluation episodes on the true reward.
//! - [`discriminator`]: D(s, a) (eq 10), its BCE loss (eq 9, 22) and reward variants (eq 16).
//! - [`run_dir`]: run directories, metrics, summaries, checkpoints and resume.
//! - [`nets`]: the GAIL networks and optimizers on [`crate::nn`] (initialisation, Adam settings).
//! - [`plot`]: learning-curve PNGs.

pub mod bc;
pub mod config;
pub mod discriminator;
pub mod evaluate;
pub mod expert;
pub mod nets;
mod overrides;
pub mod plot;
pub mod policies;
pub mod qgail;
pub mod run_dir;
pub mod runner;
