//! The hyperparameters of PPO's advantage estimation and update, one documented struct shared
//! by every algorithm built on PPO: the PPO experts, A3C+PPO and (Q)GAIL.

use serde::{Deserialize, Serialize};

use crate::rl::RlError;

/// How a rollout is cut into minibatches.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Minibatches {
    /// Every epoch shuffles all transitions and cuts them into `minibatch_size` chunks
    /// (CleanRL, SB3).
    #[default]
    Shuffled,
    /// One minibatch per environment copy (its whole trajectory of the rollout), the copies
    /// in a shuffled order every epoch: A3C's per-worker gradient pushes, in a fixed order.
    PerEnv,
}

/// Over which transitions advantages are standardised to zero mean and unit variance (with
/// the sample standard deviation, n − 1, and 1e-8 added to it).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AdvNorm {
    /// Each minibatch on its own (CleanRL's `norm_adv`).
    #[default]
    Minibatch,
    /// The whole rollout at once.
    Batch,
    /// Not at all.
    Off,
}

/// GAE (eq 16) and the clipped update (eq 11–12, 17).
///
/// The loss of a minibatch is `L = −J^CLIP + vf_coef · mean((V − R)²) − ent_coef · H[π]`:
/// the value loss is the plain mean squared error of eq 17, weighted by `vf_coef` (CleanRL
/// writes ½·MSE with `vf_coef` = 0.5 meaning the same as our 0.25; SB3 uses the plain MSE).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    /// Discount γ (table D1: 0.99).
    pub gamma: f64,
    /// GAE trace decay λ (the paper's ξ / τ in eq 16; table D1: 0.95).
    pub gae_lambda: f64,
    /// ε of eq 12: the ratio is clipped to [1 − ε, 1 + ε] (table D1: 0.2).
    pub clip_coef: f64,
    /// Also clip the value prediction to V_old ± ε (CleanRL's `clip_vloss`).
    pub clip_vloss: bool,
    /// Passes over the rollout per iteration (table D1: 60).
    pub epochs: usize,
    /// Transitions per minibatch when `minibatches = "shuffled"` (table D1: horizon × 10).
    pub minibatch_size: usize,
    /// `shuffled` or `per_env` (see [`Minibatches`]).
    pub minibatches: Minibatches,
    /// Weight c_e of the entropy bonus.
    pub ent_coef: f64,
    /// Weight c_v of the value loss (eq 17).
    pub vf_coef: f64,
    /// `minibatch`, `batch` or `off` (see [`AdvNorm`]).
    pub norm_adv: AdvNorm,
    /// Stop an iteration's epochs once the mean approx_kl of an epoch exceeds this (0 = never).
    pub target_kl: f64,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            gamma: 0.99,
            gae_lambda: 0.95,
            clip_coef: 0.2,
            clip_vloss: false,
            epochs: 60,
            minibatch_size: 512,
            minibatches: Minibatches::Shuffled,
            ent_coef: 0.0,
            vf_coef: 0.5,
            norm_adv: AdvNorm::Minibatch,
            target_kl: 0.0,
        }
    }
}

impl PpoConfig {
    /// Check every field; the error names the first bad one (prefixed with `prefix`, e.g.
    /// `ppo.`).
    pub fn validate(&self, prefix: &str) -> Result<(), RlError> {
        let bad = |f: &str, reason: String| Err(RlError::config(&format!("{prefix}{f}"), reason));
        for (f, v) in [("gamma", self.gamma), ("gae_lambda", self.gae_lambda)] {
            if !(0.0..=1.0).contains(&v) {
                return bad(f, format!("must be in [0, 1], got {v}"));
            }
        }
        if !(self.clip_coef > 0.0 && self.clip_coef.is_finite()) {
            return bad("clip_coef", format!("must be > 0, got {}", self.clip_coef));
        }
        if self.epochs == 0 {
            return bad("epochs", "must be at least 1".into());
        }
        if self.minibatch_size == 0 {
            return bad("minibatch_size", "must be at least 1".into());
        }
        for (f, v) in [
            ("ent_coef", self.ent_coef),
            ("vf_coef", self.vf_coef),
            ("target_kl", self.target_kl),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return bad(f, format!("must be 0 or a positive number, got {v}"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_names_the_prefixed_field() {
        assert!(PpoConfig::default().validate("ppo.").is_ok());
        let cfg = PpoConfig {
            gae_lambda: 1.5,
            ..Default::default()
        };
        let e = cfg.validate("ppo.").unwrap_err().to_string();
        assert!(e.contains("`ppo.gae_lambda`") && e.contains("1.5"), "{e}");
        let cfg = PpoConfig {
            vf_coef: f64::NAN,
            ..Default::default()
        };
        assert!(cfg
            .validate("")
            .unwrap_err()
            .to_string()
            .contains("`vf_coef`"));
    }
}
