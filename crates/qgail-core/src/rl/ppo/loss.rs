//! PPO's loss on one minibatch (eq 11–12, 17) and the statistics read off it.

use candle_core::{DType, Tensor};

use super::config::PpoConfig;
use crate::policy::Policy;
use crate::rl::critic::Critic;

/// −J^CLIP of eq 12 from the probability ratio r (eq 11) and the advantages Â:
/// `−mean(min(r·Â, clip(r, 1 − ε, 1 + ε)·Â))`, ε = `clip_coef`.
pub fn clipped_surrogate_loss(
    ratio: &Tensor,
    advantages: &Tensor,
    clip_coef: f64,
) -> candle_core::Result<Tensor> {
    let surr1 = (ratio * advantages)?;
    let surr2 = (ratio.clamp(1.0 - clip_coef, 1.0 + clip_coef)? * advantages)?;
    surr1.minimum(&surr2)?.mean_all()?.neg()
}

/// The value loss of eq 17: `mean((V − R)²)`.
pub fn value_loss(values: &Tensor, returns: &Tensor) -> candle_core::Result<Tensor> {
    (values - returns)?.sqr()?.mean_all()
}

/// One minibatch: observations, taken actions and the collection-time quantities.
pub struct Minibatch {
    pub obs: Tensor,
    pub actions: Tensor,
    pub old_log_probs: Tensor,
    /// Â, already normalised if the config says so.
    pub advantages: Tensor,
    pub returns: Tensor,
    pub old_values: Tensor,
}

/// The loss of one minibatch and what it is made of.
pub struct MinibatchLoss {
    /// What is differentiated: `policy_loss + vf_coef·value_loss − ent_coef·entropy`, or
    /// `vf_coef·value_loss` alone when the policy is held fixed.
    pub total: Tensor,
    pub policy_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    /// Σ over the minibatch of (r − 1) − log r, Schulman's low-variance KL estimator.
    pub kl_sum: f64,
    /// Number of samples whose ratio left [1 − ε, 1 + ε].
    pub clipped: usize,
}

/// The PPO loss of `mb` (eq 11–12 and 17, optionally CleanRL's clipped value loss), with
/// `clip_coef` the current ε. With `train_policy = false` only the value term is kept.
pub fn ppo_loss(
    policy: &dyn Policy,
    critic: &Critic,
    mb: &Minibatch,
    cfg: &PpoConfig,
    clip_coef: f64,
    train_policy: bool,
) -> candle_core::Result<MinibatchLoss> {
    let dist = policy.dist(&mb.obs)?;
    let log_probs = dist.log_prob(&mb.actions)?.to_dtype(DType::F32)?;
    let log_ratio = (log_probs - &mb.old_log_probs)?;
    let ratio = log_ratio.exp()?; // eq 11
    let policy_loss = clipped_surrogate_loss(&ratio, &mb.advantages, clip_coef)?;
    let values = critic.values(&mb.obs)?;
    let v_loss = if cfg.clip_vloss {
        let unclipped = (&values - &mb.returns)?.sqr()?;
        let delta = (&values - &mb.old_values)?.clamp(-clip_coef, clip_coef)?;
        let clipped = ((&mb.old_values + delta)? - &mb.returns)?.sqr()?;
        unclipped.maximum(&clipped)?.mean_all()?
    } else {
        value_loss(&values, &mb.returns)?
    };
    let entropy = dist.entropy()?.to_dtype(DType::F32)?.mean_all()?;
    let weighted_v = (&v_loss * cfg.vf_coef)?;
    let total = if !train_policy {
        weighted_v
    } else if cfg.ent_coef != 0.0 {
        ((&policy_loss + weighted_v)? - (&entropy * cfg.ent_coef)?)?
    } else {
        // The entropy term is left out of the graph when its weight is 0.
        (&policy_loss + weighted_v)?
    };
    let r = ratio.detach().to_vec1::<f32>()?;
    let kl_sum = r
        .iter()
        .map(|&r| {
            let r = r as f64;
            (r - 1.0) - r.ln()
        })
        .sum();
    let clipped = r
        .iter()
        .filter(|&&r| (r as f64 - 1.0).abs() > clip_coef)
        .count();
    let scalars = Tensor::stack(&[policy_loss, v_loss, entropy], 0)?.to_vec1::<f32>()?;
    Ok(MinibatchLoss {
        total,
        policy_loss: scalars[0] as f64,
        value_loss: scalars[1] as f64,
        entropy: scalars[2] as f64,
        kl_sum,
        clipped,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    #[test]
    fn surrogate_value_and_gradient_by_hand() -> candle_core::Result<()> {
        // r = (0.5, 1.0, 1.5), Â = (1, −1, 2), ε = 0.2:
        // min(r·Â, clip(r)·Â) = (min(0.5, 0.8), min(−1, −1), min(3, 2.4)) = (0.5, −1, 2.4)
        // loss = −(0.5 − 1 + 2.4)/3 = −0.6333…; ∂loss/∂r = −(Â/3 where unclipped) = (−1/3, 1/3, 0).
        let dev = Device::Cpu;
        let r = Var::new(&[0.5f32, 1.0, 1.5], &dev)?;
        let adv = Tensor::new(&[1.0f32, -1.0, 2.0], &dev)?;
        let loss = clipped_surrogate_loss(r.as_tensor(), &adv, 0.2)?;
        assert!((loss.to_scalar::<f32>()? + 1.9 / 3.0).abs() < 1e-6);
        let g = loss.backward()?;
        let g = g.get(r.as_tensor()).unwrap().to_vec1::<f32>()?;
        let want = [-1.0 / 3.0, 1.0 / 3.0, 0.0];
        for (a, b) in g.iter().zip(want) {
            assert!((a - b).abs() < 1e-6, "{g:?}");
        }
        let v = Tensor::new(&[1.0f32, 2.0], &dev)?;
        let ret = Tensor::new(&[0.0f32, 4.0], &dev)?;
        assert_eq!(value_loss(&v, &ret)?.to_scalar::<f32>()?, 2.5);
        Ok(())
    }
}
