//! QGAIL and classical GAIL (Algorithm 1).
//!
//! - [`algorithm`]: one iteration of Algorithm 1, read top to bottom, on [`crate::rl::ppo`].
//! - [`launch`]: the one entry point of a training run that every front end calls.
//! - [`run`]: the hooks around it: evaluation, metrics, checkpoints and exact resume, summary;
//!   [`stop`]: stopping it between iterations (a callback, Ctrl-C).
//! - [`config`]: the TOML preset schema (every hyperparameter, documented); [`adapt`]: the
//!   default configuration of a task without a preset (a user's own environment).
//! - [`build`]: the policy, value network and optimizers a preset describes.
//! - [`discriminator`]: D(s, a) (eq 10) and its BCE loss (eq 9, 22); [`reward`]: the expert
//!   reward from its logit (eq 16 and variants); [`pairs`]: the state–action pairs it judges.
//! - [`expert`]: expert demonstrations as pairs (recorded first if missing).
//! - [`finetune`]: a trained run's policy, value network and discriminator trained on under
//!   a noise model (appendix E), in a new run directory that records its parent.
//! - [`bc`]: the optional behaviour-cloning warm start of the policy.
//! - [`select`]: which of a run's policies it reports (model selection on the expert data);
//!   [`chamfer`]: the state distance it can select by.
//! - [`state`]: what a checkpoint holds; [`trained`]: preparing a run's expert and reopening a
//!   trained run.
//! - [`resources`]: a noisy run's circuit executions and shots in its metrics and summary.
//! - [`run_dir`]: run directories, metrics, summaries, checkpoint files.

pub mod adapt;
pub mod algorithm;
pub mod bc;
pub mod build;
pub mod chamfer;
pub mod config;
pub mod discriminator;
pub mod expert;
pub mod finetune;
pub mod launch;
pub mod pairs;
pub mod quantum_run;
pub mod resources;
pub mod reward;
pub mod run;
pub mod run_dir;
pub mod select;
pub mod state;
pub mod stop;
pub mod trained;
