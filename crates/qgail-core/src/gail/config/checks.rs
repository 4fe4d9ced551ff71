//! The checks of one config section's keys (`PolicyConfig::validate` and its siblings), each
//! error naming the section's prefix and the key, and the helpers every check shares: ranges,
//! finiteness, learning rates, and sizes against the allocation budget of [`crate::limits`].
//! [`GailConfig::validate`](super::GailConfig::validate) (in `validate.rs`) calls them.

use super::{ConfigError, PolicyKind};

/// The largest learning rate a config accepts (any group): see the check in `validate`.
pub const MAX_LR: f64 = 10.0;

/// Largest accepted `disc.input_noise`: D's observation inputs are standardised, so noise of
/// 100 standard deviations already hides every pair from it.
pub const MAX_INPUT_NOISE: f64 = 100.0;

pub(super) fn bad(key: &str, reason: String) -> Result<(), ConfigError> {
    Err(ConfigError::Invalid {
        key: key.into(),
        reason,
    })
}

/// `count` items of `each` bytes checked against the allocation budget of
/// [`crate::limits`]; the error names `key` and how to raise the budget.
pub(super) fn check_alloc(key: &str, count: u128, each: usize) -> Result<(), ConfigError> {
    crate::limits::check_alloc(key, count as f64, each)
        .map(|_| ())
        .map_err(|e| ConfigError::Invalid {
            key: key.into(),
            reason: e.to_string(),
        })
}

/// Scalar parameters of an MLP `input → hidden… → output`.
fn mlp_params(input: usize, hidden: &[usize], output: usize) -> u128 {
    let mut widths = vec![input as u128];
    widths.extend(hidden.iter().map(|&h| h as u128));
    widths.push(output as u128);
    widths.windows(2).map(|w| (w[0] + 1) * w[1]).sum()
}

/// `lr` checked as a learning rate of `key`. Adam moves every parameter by about `lr` per
/// step whatever the gradient's scale, so a learning rate above [`MAX_LR`] throws the
/// weights far outside any useful range (with disc.lr = 1e30 the discriminator's loss
/// reached 1e31 and its reward was noise).
fn check_lr(key: &str, lr: f64) -> Result<(), ConfigError> {
    if !(lr.is_finite() && (0.0..=MAX_LR).contains(&lr)) {
        return bad(
            key,
            format!(
                "learning rate must be in [0, {MAX_LR}] (Adam steps each parameter by about lr), got {lr}"
            ),
        );
    }
    Ok(())
}

/// `hidden` checked as the hidden widths of `key`, an MLP `input → hidden… → output`:
/// weights, gradients and two Adam moments, f32, within the allocation budget.
fn check_hidden(
    key: &str,
    input: usize,
    hidden: &[usize],
    output: usize,
) -> Result<(), ConfigError> {
    if hidden.contains(&0) {
        return bad(key, "every layer width must be at least 1".into());
    }
    check_alloc(key, mlp_params(input, hidden, output), 16)
}

/// `v` checked to be finite and in `range` (NaN and ±inf refused), for `key`; `what` says
/// what the key is.
fn check_range(
    key: &str,
    v: f64,
    range: std::ops::RangeInclusive<f64>,
    what: &str,
) -> Result<(), ConfigError> {
    if !(v.is_finite() && range.contains(&v)) {
        return bad(
            key,
            format!(
                "{what} must be a finite number in [{}, {}], got {v}",
                range.start(),
                range.end()
            ),
        );
    }
    Ok(())
}

/// `v` checked to be finite and ≥ 0 (NaN and ±inf refused), for `key`.
fn check_nonneg(key: &str, v: f64, what: &str) -> Result<(), ConfigError> {
    if !(v.is_finite() && v >= 0.0) {
        return bad(key, format!("{what} must be a finite number ≥ 0, got {v}"));
    }
    Ok(())
}

/// The largest softmax β (eq 6) accepted: β·w·⟨O⟩ is a logit, and at β = 100 with w = 1 one
/// action already has all the probability.
pub const MAX_BETA: f64 = 100.0;
/// The largest half-width of the observable weights' initialisation accepted (`out_init`).
pub const MAX_OUT_INIT: f64 = 100.0;
/// Bounds of a Gaussian policy's initial log σ: σ from 2e-9 to 2.2e4.
pub const LOG_STD_INIT_RANGE: std::ops::RangeInclusive<f64> = -20.0..=10.0;
/// The largest factor of `input_scale` accepted (an angle of 10⁴ rad per unit of input).
pub const MAX_INPUT_SCALE: f64 = 1e4;

/// What a section's checks need to know of the task.
#[derive(Clone, Copy, Debug)]
pub struct TaskDims {
    pub obs_dim: usize,
    pub act_dim: usize,
    /// Continuous (Box) actions: the policy has a Gaussian head.
    pub continuous: bool,
}

impl super::PolicyConfig {
    /// Check this `[policy]` section for a task of `dims`; errors name `prefix` + the key.
    pub fn validate(&self, prefix: &str, dims: TaskDims) -> Result<(), ConfigError> {
        let key = |k: &str| format!("{prefix}{k}");
        let TaskDims {
            obs_dim, act_dim, ..
        } = dims;
        check_range(
            &key("beta"),
            self.beta,
            1e-6..=MAX_BETA,
            "the softmax β (eq 6)",
        )?;
        check_range(
            &key("out_init"),
            self.out_init,
            0.0..=MAX_OUT_INIT,
            "the half-width of the weights' initialisation",
        )?;
        check_range(
            &key("log_std_init"),
            self.log_std_init,
            LOG_STD_INIT_RANGE,
            "the initial log σ",
        )?;
        if let Some(x) = self
            .input_scale
            .iter()
            .find(|x| !(x.is_finite() && x.abs() <= MAX_INPUT_SCALE))
        {
            return bad(
                &key("input_scale"),
                format!("every factor must be a finite number in [-{MAX_INPUT_SCALE}, {MAX_INPUT_SCALE}], got {x}"),
            );
        }
        check_nonneg(
            &key("clip_value"),
            self.clip_value,
            "the gradient clip (0 = off)",
        )?;
        check_nonneg(
            &key("max_grad_norm"),
            self.max_grad_norm,
            "the gradient norm bound (0 = off)",
        )?;
        if self.kind == PolicyKind::Mlp && !self.input_scale.is_empty() {
            return bad(
                &key("input_scale"),
                "applies to the circuit's inputs; the mlp policy has no circuit".into(),
            );
        }
        if self.kind != PolicyKind::Mlp {
            if self.layers == 0 {
                return bad(
                    &key("layers"),
                    "a VQC needs at least one variational layer".into(),
                );
            }
            let qubits = if self.qubits == 0 {
                obs_dim
            } else {
                self.qubits
            };
            // Per layer: three rotations, an entangler per pair and an encoding per qubit.
            check_alloc(
                &key("layers"),
                self.layers as u128,
                (qubits * qubits + 8 * qubits) * 64,
            )?;
            if self.shots > 100_000_000 {
                return bad(
                    &key("shots"),
                    format!("{} is more than 10⁸ shots per expectation", self.shots),
                );
            }
            if self.shots > 0
                && self.grad_method == super::CircuitGradient::Adjoint
                && !self.is_noisy()
            {
                return bad(
                    &key("grad_method"),
                    format!(
                        "`adjoint` needs exact expectations, but {} = {} estimates them from \
                         measurements, whose gradient is the parameter-shift rule on shot \
                         estimates: set {} = \"param-shift\"",
                        key("shots"),
                        self.shots,
                        key("grad_method")
                    ),
                );
            }
        }
        self.validate_noise(prefix, obs_dim)?;
        if self.kind == PolicyKind::Cqc && self.qubits == 0 {
            return bad(
                &key("qubits"),
                "the CQC policy needs an explicit qubit count".into(),
            );
        }
        check_hidden(&key("hidden"), obs_dim, &self.hidden, act_dim)?;
        let groups = self.group_names(dims.continuous);
        for (k, list) in [
            ("clip_value_groups", &self.clip_value_groups),
            ("max_grad_norm_groups", &self.max_grad_norm_groups),
        ] {
            if self.single_optimizer && !list.is_empty() {
                return bad(
                    &key(k),
                    format!("names groups, but {} puts every policy parameter in one group; leave it empty", key("single_optimizer")),
                );
            }
            if let Some(g) = list.iter().find(|g| !groups.contains(&g.as_str())) {
                return bad(
                    &key(k),
                    format!(
                        "this policy has no group `{g}` (its groups: {})",
                        groups.join(", ")
                    ),
                );
            }
        }
        let m = self.log_std_min;
        if m != f64::NEG_INFINITY {
            if !(m.is_finite() && m <= self.log_std_init) {
                return bad(
                    &key("log_std_min"),
                    format!(
                        "must be -inf (no floor) or a number at most {} ({}), got {m}",
                        key("log_std_init"),
                        self.log_std_init
                    ),
                );
            }
            if !groups.contains(&"log_std") {
                return bad(
                    &key("log_std_min"),
                    "this policy has no log σ (discrete actions); leave it out".into(),
                );
            }
            if self.single_optimizer {
                return bad(
                    &key("log_std_min"),
                    format!("{} puts log σ in one group with every other policy parameter; leave one of them out", key("single_optimizer")),
                );
            }
        }
        for (k, g) in [
            ("lr_decay_single", self.lr_decay_single),
            ("lr_decay_var", self.lr_decay_var),
            ("lr_decay_enc", self.lr_decay_enc),
            ("lr_decay_out", self.lr_decay_out),
            ("lr_decay_mlp", self.lr_decay_mlp),
        ] {
            if !(g > 0.0 && g <= 1.0) {
                return bad(
                    &key(k),
                    format!(
                        "a per-iteration decay factor must be in (0, 1] (1 = constant), got {g}"
                    ),
                );
            }
        }
        for (k, lr) in [
            ("lr_var", self.lr_var),
            ("lr_enc", self.lr_enc),
            ("lr_out", self.lr_out),
            ("lr_mlp", self.lr_mlp),
            ("lr_single", self.lr_single),
        ] {
            check_lr(&key(k), lr)?;
        }
        Ok(())
    }
}

impl super::ValueConfig {
    /// Check this `[value]` section for observations of `obs_dim`.
    pub fn validate(&self, prefix: &str, obs_dim: usize) -> Result<(), ConfigError> {
        check_hidden(&format!("{prefix}hidden"), obs_dim, &self.hidden, 1)?;
        check_lr(&format!("{prefix}lr"), self.lr)?;
        check_nonneg(
            &format!("{prefix}max_grad_norm"),
            self.max_grad_norm,
            "the gradient norm bound (0 = off)",
        )
    }
}

impl super::DiscConfig {
    /// Check this `[disc]` section for a task of `dims` (D reads the observation, the
    /// action and an absorbing-state flag).
    pub fn validate(&self, prefix: &str, dims: TaskDims) -> Result<(), ConfigError> {
        let key = |k: &str| format!("{prefix}{k}");
        let input = dims.obs_dim + dims.act_dim + 1;
        check_hidden(&key("hidden"), input, &self.hidden, 1)?;
        check_lr(&key("lr"), self.lr)?;
        check_nonneg(&key("weight_decay"), self.weight_decay, "the weight decay")?;
        check_nonneg(
            &key("logit_clip"),
            self.logit_clip,
            "the logit clip (0 = off)",
        )?;
        let noise = self.input_noise;
        if !(noise.is_finite() && (0.0..=MAX_INPUT_NOISE).contains(&noise)) {
            return bad(
                &key("input_noise"),
                format!("must be in [0, {MAX_INPUT_NOISE}] (a standard deviation on D's inputs; 0 = off), got {noise}"),
            );
        }
        if self.batch_size == 0 {
            return bad(&key("batch_size"), "must be at least 1".into());
        }
        check_alloc(&key("batch_size"), self.batch_size as u128, input * 32)
    }
}

impl super::BcConfig {
    /// Check this `[bc]` section.
    pub fn validate(&self, prefix: &str) -> Result<(), ConfigError> {
        if self.batch_size == 0 {
            return bad(&format!("{prefix}batch_size"), "must be at least 1".into());
        }
        for (k, v) in [
            ("lr_scale", self.lr_scale),
            ("gail_lr_scale", self.gail_lr_scale),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(
                    &format!("{prefix}{k}"),
                    format!("must be finite and > 0, got {v}"),
                );
            }
        }
        Ok(())
    }
}
