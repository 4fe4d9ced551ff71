//! Adam per parameter group, with per-group gradient clipping and gradient-norm reporting.
//!
//! The paper trains each parameter group with its own Adam optimizer and learning rate
//! (section 5.1: one each for the quantum ν, w, λ, the value network and the discriminator)
//! and clips gradients (table D1: element-wise range [−2, 2]; appendix D: a norm bound).
//! [`GroupOptimizer`] does exactly that over candle's
//! [`GradStore`](candle_core::backprop::GradStore): per group, optional element-wise value
//! clipping, then optional global-norm clipping, then an Adam step; it returns each group's
//! gradient norm *before* clipping (the quantity of figure D2).
//!
//! Adam here is Kingma & Ba with bias correction and *no* weight decay by default (candle's
//! `AdamW` defaults to 0.01); a non-zero `weight_decay` is decoupled (AdamW). By default
//! ([`Precision::F64`]) the update is computed in f64 on plain buffers — a handful of candle
//! calls per variable rather than a dozen tensor ops — and written back in the variable's
//! dtype; [`Precision::Native`] keeps the moments as tensors in the variable's dtype and
//! steps with candle tensor arithmetic, as PyTorch does for f32 parameters.
//!
//! The moments and step count can be exported as named tensors and imported again
//! ([`Adam::state_tensors`], [`Adam::load_state`]), so a checkpoint resumes training with
//! the same optimizer state.
//!
//! - [`adam`]: one group's [`Adam`] and the [`GroupStats`] a step reports;
//! - [`state`]: an Adam's step count and moments as named tensors, and back;
//! - [`group`]: [`GroupOptimizer`], one Adam per named group;
//! - `native_step`: the element loop of a native-precision step, candle's tensor
//!   expression bit for bit;
//! - [`clip`]: free gradient-norm and clipping functions over a `GradStore`.

pub mod adam;
pub mod clip;
pub mod group;
mod native_step;
pub mod state;

use serde::{Deserialize, Serialize};
use thiserror::Error;

pub use adam::{Adam, GroupStats};
pub use clip::{clip_grad_norm, clip_grad_value, grad_norm};
pub use group::{GroupOptimizer, ParamGroup};

/// Invalid optimizer settings; the message names the group and field.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum OptimError {
    #[error("optimizer group `{group}`: {reason}")]
    Config { group: String, reason: String },
    #[error("unknown parameter group `{0}` (known: {1})")]
    UnknownGroup(String, String),
    #[error("optimizer group `{group}`: cannot restore its state: {reason}")]
    State { group: String, reason: String },
}

/// Where [`Adam`] keeps its moments and in which precision it steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Precision {
    /// Moments, gradient norms and the update in f64 on host buffers; the new parameter is
    /// rounded to the variable's dtype once per step.
    #[default]
    F64,
    /// Moments are tensors in the variable's dtype and the step is candle tensor arithmetic
    /// in that dtype (PyTorch's behaviour for f32 parameters); each variable's squared
    /// gradient norm is summed in its dtype, the group's total in f64. The GAIL trainers use
    /// this so their recorded runs reproduce bit for bit.
    Native,
}

/// Settings of one group's Adam optimizer and clipping.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdamConfig {
    /// Learning rate.
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    /// Added to √v̂ in the denominator.
    pub eps: f64,
    /// Decoupled weight decay (AdamW); 0 gives plain Adam.
    pub weight_decay: f64,
    /// Rescale the group's gradient so its global L2 norm is at most this (after value clipping).
    pub max_grad_norm: Option<f64>,
    /// Clip every gradient element to `[-clip_value, clip_value]` (table D1 uses 2).
    pub clip_value: Option<f64>,
    /// Norm clipping scales by `max_grad_norm / (norm + norm_eps)` (PyTorch: 1e-6).
    #[serde(default = "default_norm_eps")]
    pub norm_eps: f64,
    /// Precision of the moments and the update.
    #[serde(default)]
    pub precision: Precision,
    /// Project every parameter of the group onto `[lower_bound, ∞)` after each step
    /// (projected Adam; e.g. a floor on a Gaussian policy's log σ). The moments are kept.
    #[serde(default)]
    pub lower_bound: Option<f64>,
}

fn default_norm_eps() -> f64 {
    1e-6
}

impl AdamConfig {
    /// Plain Adam (β = 0.9, 0.999, ε = 1e-8, no weight decay, no clipping, f64 arithmetic)
    /// at `lr`.
    pub fn new(lr: f64) -> Self {
        Self {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 0.0,
            max_grad_norm: None,
            clip_value: None,
            norm_eps: default_norm_eps(),
            precision: Precision::F64,
            lower_bound: None,
        }
    }
    pub fn with_eps(mut self, eps: f64) -> Self {
        self.eps = eps;
        self
    }
    pub fn with_max_grad_norm(mut self, max: Option<f64>) -> Self {
        self.max_grad_norm = max;
        self
    }
    pub fn with_clip_value(mut self, clip: Option<f64>) -> Self {
        self.clip_value = clip;
        self
    }
    pub fn with_weight_decay(mut self, wd: f64) -> Self {
        self.weight_decay = wd;
        self
    }
    pub fn with_norm_eps(mut self, eps: f64) -> Self {
        self.norm_eps = eps;
        self
    }
    pub fn with_precision(mut self, precision: Precision) -> Self {
        self.precision = precision;
        self
    }
    pub fn with_lower_bound(mut self, bound: Option<f64>) -> Self {
        self.lower_bound = bound;
        self
    }

    pub(crate) fn validate(&self, group: &str) -> Result<(), OptimError> {
        let bad = |reason: String| {
            Err(OptimError::Config {
                group: group.to_string(),
                reason,
            })
        };
        if !(self.lr.is_finite() && self.lr >= 0.0) {
            return bad(format!("`lr` must be finite and >= 0, got {}", self.lr));
        }
        for (name, b) in [("beta1", self.beta1), ("beta2", self.beta2)] {
            if !(0.0..1.0).contains(&b) {
                return bad(format!("`{name}` must be in [0, 1), got {b}"));
            }
        }
        if !(self.eps > 0.0 && self.eps.is_finite()) {
            return bad(format!("`eps` must be > 0, got {}", self.eps));
        }
        if !(self.norm_eps >= 0.0 && self.norm_eps.is_finite()) {
            return bad(format!("`norm_eps` must be >= 0, got {}", self.norm_eps));
        }
        if !(self.weight_decay >= 0.0 && self.weight_decay.is_finite()) {
            return bad(format!(
                "`weight_decay` must be >= 0, got {}",
                self.weight_decay
            ));
        }
        for (name, c) in [
            ("max_grad_norm", self.max_grad_norm),
            ("clip_value", self.clip_value),
        ] {
            if let Some(c) = c {
                if !(c > 0.0 && c.is_finite()) {
                    return bad(format!("`{name}` must be > 0, got {c}"));
                }
            }
        }
        if let Some(b) = self.lower_bound.filter(|b| !b.is_finite()) {
            return bad(format!("`lower_bound` must be finite, got {b}"));
        }
        Ok(())
    }
}

/// Helpers shared by the optimizer tests.
#[cfg(test)]
pub(crate) mod testing {
    use candle_core::{Device, Result, Tensor, Var};

    /// Σ (x − target)².
    pub fn quad_loss(x: &Var, target: &[f32]) -> Result<Tensor> {
        let t = Tensor::new(target, &Device::Cpu)?;
        (x.as_tensor() - t)?.sqr()?.sum_all()
    }

    /// The variable's values, flattened.
    pub fn values(x: &Var) -> Vec<f32> {
        x.as_tensor()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_settings_name_group_and_field() {
        let err = Adam::new("value", vec![], AdamConfig::new(-1.0)).unwrap_err();
        assert!(
            err.to_string().contains("`value`") && err.to_string().contains("`lr`"),
            "{err}"
        );
        let err = Adam::new(
            "d",
            vec![],
            AdamConfig::new(1e-3).with_clip_value(Some(0.0)),
        )
        .unwrap_err();
        assert!(err.to_string().contains("clip_value"), "{err}");
        let err = Adam::new("d", vec![], AdamConfig::new(1e-3).with_norm_eps(-1.0)).unwrap_err();
        assert!(err.to_string().contains("norm_eps"), "{err}");
    }

    #[test]
    fn old_configs_without_the_new_fields_still_parse() {
        let json = r#"{"lr":0.001,"beta1":0.9,"beta2":0.999,"eps":1e-8,"weight_decay":0.0,
                       "max_grad_norm":0.5,"clip_value":null}"#;
        let cfg: AdamConfig = serde_json::from_str(json).unwrap();
        assert_eq!(cfg, AdamConfig::new(1e-3).with_max_grad_norm(Some(0.5)));
    }
}
