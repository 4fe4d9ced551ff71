//! Action distributions: categorical softmax (eq 6) and diagonal Gaussian (eq 7).
//!
//! Log-probabilities and entropies are candle tensors so their gradients flow back
//! into whatever produced the logits or means (eq 18–20 follow by autodiff).
//! Sampling happens outside the graph with qgail's seeded RNG.

use candle_core::{DType, Result, Tensor, D};
use rand::Rng as _;
use rand_distr::{Distribution, StandardNormal};

use crate::envs::Action;
use crate::rng::Rng;

const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// A batch of action distributions.
#[derive(Clone, Debug)]
pub enum ActionDist {
    /// π(a|s) = softmax(logits)_a; `logits` is `[B, n]`. For the quantum policy the logits
    /// are β·⟨O_a⟩ (eq 6).
    Categorical { logits: Tensor },
    /// N(mean, exp(log_std)²) per action dimension; `mean` is `[B, d]`, `log_std` is `[d]`
    /// (eq 7).
    Gaussian { mean: Tensor, log_std: Tensor },
}

impl ActionDist {
    /// Batch size.
    pub fn batch(&self) -> Result<usize> {
        match self {
            ActionDist::Categorical { logits } => logits.dim(0),
            ActionDist::Gaussian { mean, .. } => mean.dim(0),
        }
    }

    /// log π(a|s) for each row, shape `[B]`. `actions` is `[B]` (u32 indices) for a
    /// categorical distribution and `[B, d]` (f32) for a Gaussian.
    pub fn log_prob(&self, actions: &Tensor) -> Result<Tensor> {
        match self {
            ActionDist::Categorical { logits } => {
                let logp = candle_nn::ops::log_softmax(logits, D::Minus1)?;
                let idx = actions.to_dtype(DType::U32)?.unsqueeze(1)?;
                logp.gather(&idx, 1)?.squeeze(1)
            }
            ActionDist::Gaussian { mean, log_std } => {
                let log_std = log_std.unsqueeze(0)?.broadcast_as(mean.shape())?;
                let z = (actions.to_dtype(mean.dtype())? - mean)?.div(&log_std.exp()?)?;
                // -½z² - log σ - ½ log 2π, summed over action dimensions.
                let per_dim = ((z.sqr()? * -0.5)? - &log_std)?.affine(1.0, -0.5 * LN_2PI)?;
                per_dim.sum(1)
            }
        }
    }

    /// Entropy of each row, shape `[B]`.
    pub fn entropy(&self) -> Result<Tensor> {
        match self {
            ActionDist::Categorical { logits } => {
                let logp = candle_nn::ops::log_softmax(logits, D::Minus1)?;
                (logp.exp()? * &logp)?.sum(1)?.neg()
            }
            ActionDist::Gaussian { mean, log_std } => {
                let per_row = log_std.affine(1.0, 0.5 + 0.5 * LN_2PI)?.sum_all()?;
                per_row.broadcast_as(mean.dim(0)?)?.contiguous()
            }
        }
    }

    /// Draw one action per row with `rng` (no gradient).
    pub fn sample(&self, rng: &mut Rng) -> Result<Vec<Action>> {
        match self {
            ActionDist::Categorical { logits } => {
                let probs = candle_nn::ops::softmax(logits, D::Minus1)?
                    .to_dtype(DType::F64)?
                    .to_vec2::<f64>()?;
                Ok(probs
                    .iter()
                    .map(|p| Action::Discrete(sample_index(p, rng)))
                    .collect())
            }
            ActionDist::Gaussian { mean, log_std } => {
                let mean = mean.to_dtype(DType::F64)?.to_vec2::<f64>()?;
                let std: Vec<f64> = log_std
                    .to_dtype(DType::F64)?
                    .to_vec1::<f64>()?
                    .into_iter()
                    .map(f64::exp)
                    .collect();
                Ok(mean
                    .iter()
                    .map(|m| {
                        let a = m
                            .iter()
                            .zip(&std)
                            .map(|(mu, s)| {
                                let n: f64 = StandardNormal.sample(rng);
                                mu + s * n
                            })
                            .collect();
                        Action::Continuous(a)
                    })
                    .collect())
            }
        }
    }

    /// The most likely action per row (argmax or the mean), for deterministic evaluation.
    pub fn mode(&self) -> Result<Vec<Action>> {
        match self {
            ActionDist::Categorical { logits } => {
                let idx = logits.argmax(D::Minus1)?.to_vec1::<u32>()?;
                Ok(idx
                    .into_iter()
                    .map(|i| Action::Discrete(i as usize))
                    .collect())
            }
            ActionDist::Gaussian { mean, .. } => Ok(mean
                .to_dtype(DType::F64)?
                .to_vec2::<f64>()?
                .into_iter()
                .map(Action::Continuous)
                .collect()),
        }
    }
}

/// Inverse-CDF draw from a probability vector (robust to rounding: falls back to the last index).
fn sample_index(p: &[f64], rng: &mut Rng) -> usize {
    let u: f64 = rng.random();
    let mut acc = 0.0;
    for (i, pi) in p.iter().enumerate() {
        acc += pi;
        if u < acc {
            return i;
        }
    }
    p.len() - 1
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    #[test]
    fn categorical_log_prob_and_entropy_match_closed_form() -> Result<()> {
        let dev = Device::Cpu;
        let logits = Tensor::new(&[[0.5f32, -1.0, 2.0], [0.0, 0.0, 0.0]], &dev)?;
        let d = ActionDist::Categorical { logits };
        let lp = d
            .log_prob(&Tensor::new(&[2u32, 1], &dev)?)?
            .to_vec1::<f32>()?;
        let z: f64 = [0.5f64, -1.0, 2.0].iter().map(|x| x.exp()).sum();
        assert!((lp[0] as f64 - (2.0 - z.ln())).abs() < 1e-6);
        assert!((lp[1] as f64 + 3f64.ln()).abs() < 1e-6);
        let h = d.entropy()?.to_vec1::<f32>()?;
        assert!((h[1] as f64 - 3f64.ln()).abs() < 1e-6);
        Ok(())
    }

    #[test]
    fn categorical_grad_is_onehot_minus_probs() -> Result<()> {
        // ∂ log π(a)/∂ logit_b = δ_ab − π_b (eq 19 with β·⟨O⟩ as logits).
        let dev = Device::Cpu;
        let v = Var::new(&[[0.3f32, -0.2]], &dev)?;
        let d = ActionDist::Categorical {
            logits: v.as_tensor().clone(),
        };
        let g = d
            .log_prob(&Tensor::new(&[0u32], &dev)?)?
            .sum_all()?
            .backward()?;
        let g = g.get(v.as_tensor()).unwrap().to_vec2::<f32>()?;
        let p0 = 1.0 / (1.0 + (-0.5f64).exp());
        assert!((g[0][0] as f64 - (1.0 - p0)).abs() < 1e-6);
        assert!((g[0][1] as f64 + (1.0 - p0)).abs() < 1e-6);
        Ok(())
    }

    #[test]
    fn gaussian_log_prob_and_grad_match_eq20() -> Result<()> {
        let dev = Device::Cpu;
        let mean = Var::new(&[[0.2f32, -1.0]], &dev)?;
        let log_std = Var::new(&[0.1f32, -0.3], &dev)?;
        let d = ActionDist::Gaussian {
            mean: mean.as_tensor().clone(),
            log_std: log_std.as_tensor().clone(),
        };
        let a = Tensor::new(&[[0.5f32, -0.5]], &dev)?;
        let lp = d.log_prob(&a)?;
        let want: f64 = [(0.5f64, 0.2f64, 0.1f64), (-0.5, -1.0, -0.3)]
            .iter()
            .map(|(a, m, ls)| {
                let s = f64::exp(*ls);
                -0.5 * ((a - m) / s).powi(2) - ls - 0.5 * LN_2PI
            })
            .sum();
        assert!((lp.to_vec1::<f32>()?[0] as f64 - want).abs() < 1e-5);
        let g = lp.sum_all()?.backward()?;
        let gm = g.get(mean.as_tensor()).unwrap().to_vec2::<f32>()?;
        // eq 20: ∂ log π/∂μ = (a − μ)/σ².
        let want0 = (0.5 - 0.2) / f64::exp(0.2);
        assert!((gm[0][0] as f64 - want0).abs() < 1e-5);
        let h = d.entropy()?.to_vec1::<f32>()?;
        let want_h = 2.0 * (0.5 + 0.5 * LN_2PI) + 0.1 - 0.3;
        assert!((h[0] as f64 - want_h).abs() < 1e-5);
        Ok(())
    }

    #[test]
    fn sampling_is_seeded() -> Result<()> {
        let dev = Device::Cpu;
        let d = ActionDist::Categorical {
            logits: Tensor::new(&[[0.0f32, 1.0, -1.0]; 64], &dev)?,
        };
        let a = d.sample(&mut crate::rng::rng(3))?;
        let b = d.sample(&mut crate::rng::rng(3))?;
        assert_eq!(a, b);
        Ok(())
    }
}
