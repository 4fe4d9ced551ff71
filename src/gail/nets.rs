//! How (Q)GAIL builds its classical networks and optimizers on [`crate::nn`].
//!
//! Every GAIL MLP (value network, discriminator, MLP policy, CQC front end) uses
//! [`Init::ScaledUniform`]: PyTorch's U(−1/√fan_in, 1/√fan_in) drawn from the network's own
//! seeded stream, scale 1 for hidden layers and a per-network scale for the output layer.
//! Every GAIL optimizer is [`Adam`](crate::nn::Adam) in [`Precision::Native`] (moments and
//! tensor arithmetic in the parameters' dtype) with the norm-clipping ε of 1e-12, so a seed
//! reproduces earlier runs' metrics bit for bit.

use candle_core::Device;

use crate::nn::{Activation, AdamConfig, Init, Mlp, MlpConfig, Precision};
use crate::rng::Rng;

/// The ε in `max_grad_norm / (norm + ε)` of the GAIL optimizers.
pub const NORM_EPS: f64 = 1e-12;

/// Parse the activation named by config key `key` (`tanh` or `relu`).
pub fn activation(key: &str, name: &str) -> anyhow::Result<Activation> {
    name.parse()
        .map_err(|e| anyhow::anyhow!("config key `{key}`: {e}"))
}

/// `input → hidden… → output` with `act`, hidden layers at scale 1 and the output layer at
/// `out_scale` (see the module docs).
pub fn mlp(
    input: usize,
    hidden: &[usize],
    output: usize,
    act: Activation,
    out_scale: f64,
    rng: &mut Rng,
    dev: &Device,
) -> anyhow::Result<Mlp> {
    let cfg = MlpConfig::new(input, hidden, output)
        .with_activation(act)
        .with_init(
            Init::ScaledUniform { scale: 1.0 },
            Init::ScaledUniform { scale: out_scale },
        );
    Ok(Mlp::new(cfg, rng, dev)?)
}

/// Adam at `lr`; `clip_value`, `max_grad_norm` and `weight_decay` follow the config's
/// convention that 0 turns them off.
pub fn adam(lr: f64, clip_value: f64, max_grad_norm: f64, weight_decay: f64) -> AdamConfig {
    let on = |x: f64| (x > 0.0).then_some(x);
    AdamConfig::new(lr)
        .with_clip_value(on(clip_value))
        .with_max_grad_norm(on(max_grad_norm))
        .with_weight_decay(weight_decay)
        .with_norm_eps(NORM_EPS)
        .with_precision(Precision::Native)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_switches_clipping_off_and_names_are_checked() {
        let a = adam(1e-3, 0.0, 0.5, 0.0);
        assert_eq!((a.clip_value, a.max_grad_norm), (None, Some(0.5)));
        assert_eq!(a.precision, Precision::Native);
        let e = activation("value.activation", "gelu").unwrap_err();
        assert!(e.to_string().contains("value.activation"), "{e}");
        let m = mlp(
            3,
            &[4],
            1,
            Activation::Tanh,
            0.1,
            &mut crate::rng::rng(0),
            &Device::Cpu,
        )
        .unwrap();
        assert_eq!(m.num_params(), 3 * 4 + 4 + 4 + 1);
    }
}
