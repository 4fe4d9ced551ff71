//! Classical MLP policies: categorical (softmax over logits) for discrete action spaces and
//! diagonal Gaussian with a trainable, state-independent log-std for continuous ones.
//!
//! These are the classical counterparts of eq 6–7: the MLP plays the role of the weighted
//! observables ⟨O_a⟩. The output layer is initialised orthogonally with gain 0.01 so the
//! initial policy is close to uniform (categorical) or centred (Gaussian), as CleanRL does.

use candle_core::{Device, Result as CResult, Tensor, Var};

use super::{ActionDist, ParamGroup, Policy};
use crate::envs::Space;
use crate::nn::{Activation, Init, Mlp, MlpConfig, NnError};
use crate::rng::Rng;

/// Architecture of an [`MlpPolicy`].
#[derive(Clone, Debug, PartialEq)]
pub struct MlpPolicyConfig {
    /// Hidden widths of the network.
    pub hidden: Vec<usize>,
    pub activation: Activation,
    /// Initial log standard deviation of a Gaussian policy (ignored for discrete actions).
    pub init_log_std: f64,
}

impl Default for MlpPolicyConfig {
    fn default() -> Self {
        Self {
            hidden: vec![64, 64],
            activation: Activation::Tanh,
            init_log_std: 0.0,
        }
    }
}

/// An MLP policy for a discrete or a continuous action space.
#[derive(Clone, Debug)]
pub enum MlpPolicy {
    /// π(a|s) = softmax(net(s))_a.
    Categorical { net: Mlp },
    /// π(a|s) = N(net(s), exp(log_std)²).
    Gaussian { net: Mlp, log_std: Var },
}

impl MlpPolicy {
    /// A policy for observations of width `obs_dim` acting in `action_space`.
    pub fn new(
        obs_dim: usize,
        action_space: &Space,
        config: &MlpPolicyConfig,
        rng: &mut Rng,
        device: &Device,
    ) -> Result<Self, NnError> {
        let out = action_space.dim();
        let mlp_config = MlpConfig::new(obs_dim, &config.hidden, out)
            .with_activation(config.activation)
            .with_init(
                Init::Orthogonal {
                    gain: std::f64::consts::SQRT_2,
                },
                Init::Orthogonal { gain: 0.01 },
            );
        let net = Mlp::new(mlp_config, rng, device)?;
        match action_space {
            Space::Discrete { .. } => Ok(Self::Categorical { net }),
            Space::Box { .. } => {
                if !config.init_log_std.is_finite() {
                    return Err(NnError::Config("`init_log_std` must be finite".into()));
                }
                let log_std =
                    Var::from_tensor(&Tensor::full(config.init_log_std as f32, out, device)?)?;
                Ok(Self::Gaussian { net, log_std })
            }
        }
    }

    pub fn net(&self) -> &Mlp {
        match self {
            Self::Categorical { net } | Self::Gaussian { net, .. } => net,
        }
    }

    /// Variables by checkpoint name: `actor.layer{i}.weight|bias` and, for a Gaussian, `log_std`.
    pub fn named_vars(&self) -> Vec<(String, Var)> {
        let mut vars = self.net().named_vars("actor.");
        if let Self::Gaussian { log_std, .. } = self {
            vars.push(("log_std".into(), log_std.clone()));
        }
        vars
    }
}

impl Policy for MlpPolicy {
    fn dist(&self, obs: &Tensor) -> CResult<ActionDist> {
        match self {
            Self::Categorical { net } => Ok(ActionDist::Categorical {
                logits: net.forward(obs)?,
            }),
            Self::Gaussian { net, log_std } => Ok(ActionDist::Gaussian {
                mean: net.forward(obs)?,
                log_std: log_std.as_tensor().clone(),
            }),
        }
    }

    /// `actor` (the network) and, for a Gaussian, `log_std`.
    fn param_groups(&self) -> Vec<ParamGroup> {
        let mut groups = vec![ParamGroup::new("actor", self.net().vars())];
        if let Self::Gaussian { log_std, .. } = self {
            groups.push(ParamGroup::new("log_std", vec![log_std.clone()]));
        }
        groups
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::rng;
    use candle_core::DType;

    #[test]
    fn categorical_starts_near_uniform() -> anyhow::Result<()> {
        let dev = Device::Cpu;
        let p = MlpPolicy::new(
            4,
            &Space::Discrete { n: 2 },
            &MlpPolicyConfig::default(),
            &mut rng(0),
            &dev,
        )?;
        let obs = Tensor::new(&[[0.1f32, -0.2, 0.03, 0.5]], &dev)?;
        let h = p.dist(&obs)?.entropy()?.to_vec1::<f32>()?[0];
        assert!((h - 2f32.ln()).abs() < 1e-3, "{h}");
        assert_eq!(p.param_groups().len(), 1);
        assert_eq!(p.num_params(), 4 * 64 + 64 + 64 * 64 + 64 + 64 * 2 + 2);
        Ok(())
    }

    #[test]
    fn gaussian_has_trainable_log_std() -> anyhow::Result<()> {
        let dev = Device::Cpu;
        let space = Space::Box {
            low: vec![-1.0; 3],
            high: vec![1.0; 3],
        };
        let cfg = MlpPolicyConfig {
            hidden: vec![8],
            init_log_std: -0.5,
            ..Default::default()
        };
        let p = MlpPolicy::new(8, &space, &cfg, &mut rng(0), &dev)?;
        let groups = p.param_groups();
        assert_eq!(
            groups.iter().map(|g| g.name.as_str()).collect::<Vec<_>>(),
            ["actor", "log_std"]
        );
        let obs = Tensor::zeros((2, 8), DType::F32, &dev)?;
        let d = p.dist(&obs)?;
        let a = Tensor::zeros((2, 3), DType::F32, &dev)?;
        let g = d.log_prob(&a)?.sum_all()?.backward()?;
        assert!(g.get(groups[1].vars[0].as_tensor()).is_some());
        assert!(p.named_vars().iter().any(|(n, _)| n == "log_std"));
        Ok(())
    }
}
