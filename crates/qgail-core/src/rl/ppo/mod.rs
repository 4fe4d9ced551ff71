//! Proximal policy optimisation (Schulman et al. 2017), written once and used by every
//! algorithm here: the PPO experts ([`train`]), A3C+PPO ([`crate::rl::a3c_ppo`]) and (Q)GAIL
//! ([`crate::gail::algorithm`]). One iteration is
//!
//! 1. [`RolloutCollector::collect`]: `num_steps × num_envs` time-major transitions sampled
//!    with any [`crate::policy::Policy`] (MLP, QC or CQC), with log π_old, V(s_t), the
//!    terminated and truncated flags and the bootstrap values of truncated episodes' final
//!    observations; GAIL then replaces the rewards with the discriminator's;
//! 2. [`Batch::from_rollout`]: advantages Â_t by GAE (eq 16; [`gae::gae`]) and value targets
//!    R_t = Â_t + V(s_t), with an optional absorbing-state value for terminated steps;
//! 3. [`update`]: epochs of minibatch steps on L = −J^CLIP (eq 11–12) + c_v·MSE(V, R) (eq 17)
//!    − c_e·H[π], each parameter group with its own optimizer and clipping, the gradient
//!    norm of every group logged per step (see [`update`]'s module for the conventions).
//!
//! Every hyperparameter of 2–3 is in [`PpoConfig`].

pub mod batch;
pub mod config;
pub mod gae;
pub mod loss;
pub mod rollout;
pub mod train;
pub mod update;

pub use batch::Batch;
pub use config::{AdvNorm, Minibatches, PpoConfig};
pub use loss::{clipped_surrogate_loss, value_loss};
pub use rollout::{CollectorSnapshot, Rollout, RolloutActions, RolloutCollector};
pub use train::{train, IterationLog, PpoOutcome, PpoTrainConfig};
pub use update::{update, GroupNorms, Learner, UpdateStats};
