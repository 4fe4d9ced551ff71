//! The random-policy level of a robustness study: actions that ignore the observation.

use candle_core::{DType, Result, Tensor};

use qgail_core::envs::Space;
use qgail_core::policy::{ActionDist, Policy};

/// Uniform over discrete actions; for a box, a Gaussian at its centre with the variance
/// of the uniform distribution over it ((high − low)²/12 per dimension; N(0, 1) where a
/// bound is infinite), which the environment clips. Evaluate it with sampled actions.
pub struct RandomPolicy {
    space: Space,
}

impl RandomPolicy {
    pub fn new(space: Space) -> Self {
        Self { space }
    }
}

impl Policy for RandomPolicy {
    fn dist(&self, obs: &Tensor) -> Result<ActionDist> {
        let (b, _) = obs.dims2()?;
        let dev = obs.device();
        Ok(match &self.space {
            Space::Discrete { n } => ActionDist::Categorical {
                logits: Tensor::zeros((b, *n), DType::F32, dev)?,
            },
            Space::Box { low, high } => {
                let finite = |l: f64, h: f64| (l.is_finite() && h.is_finite()).then_some((l, h));
                let (mean, log_std): (Vec<f32>, Vec<f32>) = low
                    .iter()
                    .zip(high)
                    .map(|(&l, &h)| match finite(l, h) {
                        Some((l, h)) => (0.5 * (l + h), ((h - l) / 12f64.sqrt()).ln()),
                        None => (0.0, 0.0),
                    })
                    .map(|(m, s)| (m as f32, s as f32))
                    .unzip();
                let d = mean.len();
                ActionDist::Gaussian {
                    mean: Tensor::from_vec(mean, (1, d), dev)?.repeat((b, 1))?,
                    log_std: Tensor::from_vec(log_std, d, dev)?,
                }
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    #[test]
    fn uniform_logits_and_the_boxes_moments() {
        let obs = Tensor::zeros((3, 2), DType::F32, &Device::Cpu).unwrap();
        let d = RandomPolicy::new(Space::Discrete { n: 4 })
            .dist(&obs)
            .unwrap();
        let ActionDist::Categorical { logits } = d else {
            panic!()
        };
        assert_eq!(logits.dims(), [3, 4]);
        assert_eq!(
            logits
                .abs()
                .unwrap()
                .sum_all()
                .unwrap()
                .to_scalar::<f32>()
                .unwrap(),
            0.0
        );
        let space = Space::Box {
            low: vec![-4.0, 0.0],
            high: vec![4.0, f64::INFINITY],
        };
        let ActionDist::Gaussian { mean, log_std } = RandomPolicy::new(space).dist(&obs).unwrap()
        else {
            panic!()
        };
        assert_eq!(mean.to_vec2::<f32>().unwrap(), vec![vec![0.0, 0.0]; 3]);
        let s: Vec<f32> = log_std.exp().unwrap().to_vec1().unwrap();
        assert!(
            (s[0] as f64 - 8.0 / 12f64.sqrt()).abs() < 1e-6 && s[1] == 1.0,
            "{s:?}"
        );
    }
}
