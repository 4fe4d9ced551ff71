//! The separate value network V_{W_v}(s) of eq 8 (an MLP with one output), trained by the
//! squared error of eq 17.

use candle_core::{Device, Result as CResult, Tensor, Var};

use crate::nn::{Activation, Mlp, MlpConfig, NnError};
use crate::policy::{MlpInit, ParamGroup};
use crate::rng::Rng;

/// A state-value network.
#[derive(Clone, Debug)]
pub struct Critic {
    net: Mlp,
}

impl Critic {
    /// `obs_dim → hidden… → 1`, hidden layers as `init` says and the output layer at scale 1
    /// (orthogonal gain 1 for [`MlpInit::Orthogonal`], U(±1/√fan_in) for [`MlpInit::Uniform`]).
    pub fn new(
        obs_dim: usize,
        hidden: &[usize],
        activation: Activation,
        init: MlpInit,
        rng: &mut Rng,
        device: &Device,
    ) -> Result<Self, NnError> {
        let (h, out) = init.layers(1.0);
        let cfg = MlpConfig::new(obs_dim, hidden, 1)
            .with_activation(activation)
            .with_init(h, out);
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
