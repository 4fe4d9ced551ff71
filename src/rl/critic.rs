//! The separate value network V_{W_v}(s) of eq 8 (an MLP with one output), trained by the
//! squared error of eq 17.

use candle_core::{Device, Result as CResult, Tensor, Var};

use crate::nn::{Activation, Init, Mlp, MlpConfig, NnError};
use crate::policy::ParamGroup;
use crate::rng::Rng;

/// A state-value network.
#[derive(Clone, Debug)]
pub struct Critic {
    net: Mlp,
}

impl Critic {
    /// `obs_dim → hidden… → 1`, orthogonal initialisation (gain √2, output gain 1).
    pub fn new(
        obs_dim: usize,
        hidden: &[usize],
        activation: Activation,
        rng: &mut Rng,
        device: &Device,
    ) -> Result<Self, NnError> {
        let cfg = MlpConfig::new(obs_dim, hidden, 1)
            .with_activation(activation)
            .with_init(
                Init::Orthogonal {
                    gain: std::f64::consts::SQRT_2,
                },
                Init::Orthogonal { gain: 1.0 },
            );
        Ok(Self {
            net: Mlp::new(cfg, rng, device)?,
        })
    }

    /// V(s) for a batch `[B, obs_dim]` → `[B]`.
    pub fn values(&self, obs: &Tensor) -> CResult<Tensor> {
        self.net.forward(obs)?.squeeze(1)
    }

    pub fn net(&self) -> &Mlp {
        &self.net
    }

    /// The value network's variables as the group `value`.
    pub fn param_group(&self) -> ParamGroup {
        ParamGroup::new("value", self.net.vars())
    }

    /// Variables by checkpoint name: `critic.layer{i}.weight|bias`.
    pub fn named_vars(&self) -> Vec<(String, Var)> {
        self.net.named_vars("critic.")
    }
}
