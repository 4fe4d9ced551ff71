//! A small seeded MLP on candle (eq 8 and 10): `Linear → act → … → Linear`.
//!
//! Weights are drawn from qgail's own seeded RNG (candle's CPU RNG cannot be seeded):
//! PyTorch's default `U(−1/√fan_in, 1/√fan_in)` for hidden layers, and the same scaled by
//! `out_scale` for the output layer (a small output scale starts a policy near uniform and a
//! discriminator near D = ½).

use candle_core::{DType, Device, Result, Tensor, Var};
use rand::Rng as _;

use crate::rng::Rng;

/// Hidden-layer nonlinearity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Activation {
    Tanh,
    Relu,
}

impl Activation {
    /// Parse `tanh` / `relu` (the config validates names first).
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "tanh" => Some(Self::Tanh),
            "relu" => Some(Self::Relu),
            _ => None,
        }
    }

    fn apply(self, x: &Tensor) -> Result<Tensor> {
        match self {
            Self::Tanh => x.tanh(),
            Self::Relu => x.relu(),
        }
    }
}

/// Fully connected network with f32 weights.
#[derive(Clone, Debug)]
pub struct Mlp {
    /// (weight `[out, in]`, bias `[out]`) per layer.
    layers: Vec<(Var, Var)>,
    act: Activation,
}

impl Mlp {
    /// `sizes` = `[in, hidden…, out]`.
    pub fn new(
        sizes: &[usize],
        act: Activation,
        out_scale: f64,
        rng: &mut Rng,
        dev: &Device,
    ) -> Result<Self> {
        if sizes.len() < 2 || sizes.contains(&0) {
            candle_core::bail!(
                "an MLP needs at least input and output sizes, all positive: {sizes:?}"
            );
        }
        let mut layers = Vec::new();
        for (i, w) in sizes.windows(2).enumerate() {
            let (fan_in, fan_out) = (w[0], w[1]);
            let bound = 1.0 / (fan_in as f64).sqrt();
            let scale = if i + 2 == sizes.len() { out_scale } else { 1.0 };
            let weight: Vec<f32> = (0..fan_in * fan_out)
                .map(|_| (scale * rng.random_range(-bound..bound)) as f32)
                .collect();
            let bias: Vec<f32> = (0..fan_out)
                .map(|_| (scale * rng.random_range(-bound..bound)) as f32)
                .collect();
            layers.push((
                Var::from_tensor(&Tensor::from_vec(weight, (fan_out, fan_in), dev)?)?,
                Var::from_tensor(&Tensor::from_vec(bias, fan_out, dev)?)?,
            ));
        }
        Ok(Self { layers, act })
    }

    /// `x` is `[B, in]` f32; returns `[B, out]`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let mut h = x.clone();
        let last = self.layers.len() - 1;
        for (i, (w, b)) in self.layers.iter().enumerate() {
            h = h
                .matmul(&w.as_tensor().t()?)?
                .broadcast_add(b.as_tensor())?;
            if i < last {
                h = self.act.apply(&h)?;
            }
        }
        Ok(h)
    }

    /// Trainable variables in a fixed order (w0, b0, w1, b1, …).
    pub fn vars(&self) -> Vec<Var> {
        self.layers
            .iter()
            .flat_map(|(w, b)| [w.clone(), b.clone()])
            .collect()
    }

    /// Named tensors for a checkpoint (`{prefix}.{layer}.weight|bias`).
    pub fn named_tensors(&self, prefix: &str) -> Vec<(String, Tensor)> {
        let mut out = Vec::new();
        for (i, (w, b)) in self.layers.iter().enumerate() {
            out.push((format!("{prefix}.{i}.weight"), w.as_tensor().clone()));
            out.push((format!("{prefix}.{i}.bias"), b.as_tensor().clone()));
        }
        out
    }

    /// Restore from tensors written by [`Mlp::named_tensors`]; shapes must match.
    pub fn load(&self, prefix: &str, get: &dyn Fn(&str) -> Option<Tensor>) -> Result<()> {
        for (name, var) in self.named_tensors(prefix).into_iter().zip(self.vars()) {
            let t = get(&name.0)
                .ok_or_else(|| candle_core::Error::Msg(format!("checkpoint lacks `{}`", name.0)))?;
            if t.dims() != var.dims() {
                candle_core::bail!(
                    "checkpoint tensor `{}` has shape {:?}, expected {:?}",
                    name.0,
                    t.dims(),
                    var.dims()
                );
            }
            var.set(&t.to_dtype(DType::F32)?)?;
        }
        Ok(())
    }

    /// Number of scalar parameters.
    pub fn num_params(&self) -> usize {
        self.vars().iter().map(|v| v.elem_count()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_seeding_and_count() -> Result<()> {
        let dev = Device::Cpu;
        let a = Mlp::new(
            &[3, 8, 2],
            Activation::Tanh,
            1.0,
            &mut crate::rng::rng(1),
            &dev,
        )?;
        let b = Mlp::new(
            &[3, 8, 2],
            Activation::Tanh,
            1.0,
            &mut crate::rng::rng(1),
            &dev,
        )?;
        let x = Tensor::new(&[[0.1f32, -0.2, 0.3], [1.0, 2.0, 3.0]], &dev)?;
        let ya = a.forward(&x)?.to_vec2::<f32>()?;
        assert_eq!(ya, b.forward(&x)?.to_vec2::<f32>()?);
        assert_eq!(ya.len(), 2);
        assert_eq!(ya[0].len(), 2);
        assert_eq!(a.num_params(), 3 * 8 + 8 + 8 * 2 + 2);
        Ok(())
    }
}
