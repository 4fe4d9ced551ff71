//! The expert reward e_t from D's logit z = logit D(s, a) (D = σ(z) is the probability that a
//! pair is the policy's, [`super::discriminator`]).
//!
//! The variants, per pair:
//!
//! | `RewardKind` | e_t                | in terms of z    | sign          |
//! |--------------|--------------------|------------------|---------------|
//! | `NegLogD`    | −log D (eq 16)     | softplus(−z)     | > 0 (survival bonus) |
//! | `Logit`      | log(1−D) − log D   | −z               | either        |
//! | `Log1mD`     | log(1−D)           | −softplus(z)     | < 0 (per-step cost) |

use candle_core::{Result, Tensor};

use super::config::RewardKind;

/// e_t from the logit z = logit D(s, a) (module table).
pub fn reward_from_logit(kind: RewardKind, z: f64) -> f64 {
    match kind {
        RewardKind::NegLogD => softplus(-z),
        RewardKind::Logit => -z,
        RewardKind::Log1mD => -softplus(z),
    }
}

/// softplus(x) = ln(1 + eˣ), without overflow for large |x|.
pub fn softplus(x: f64) -> f64 {
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

/// [`softplus`] element-wise on a tensor.
pub fn softplus_t(x: &Tensor) -> Result<Tensor> {
    x.relu()? + (x.abs()?.neg()?.exp()? + 1.0)?.log()?
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reward_variants_closed_form() {
        // D = σ(z) = 0.25 ⇒ z = ln(1/3).
        let z = (1.0f64 / 3.0).ln();
        assert!((reward_from_logit(RewardKind::NegLogD, z) - -(0.25f64).ln()).abs() < 1e-12);
        assert!(
            (reward_from_logit(RewardKind::Logit, z) - (0.75f64.ln() - 0.25f64.ln())).abs() < 1e-12
        );
        assert!((reward_from_logit(RewardKind::Log1mD, z) - 0.75f64.ln()).abs() < 1e-12);
        // Large |z| neither overflows nor loses the value: softplus(800) = 800.
        assert_eq!(reward_from_logit(RewardKind::NegLogD, -800.0), 800.0);
        assert_eq!(reward_from_logit(RewardKind::Log1mD, 800.0), -800.0);
    }
}
