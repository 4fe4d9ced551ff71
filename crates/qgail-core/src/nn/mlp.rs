//! Multi-layer perceptrons on candle (the value network of eq 8, the discriminator of eq 10,
//! classical policies).
//!
//! `y = W_L(σ(… σ(W_1 x + b_1) …)) + b_L`: the activation σ is applied after every hidden
//! layer, never after the output layer. Weights are stored PyTorch-style as `[out, in]`
//! and named `layer{i}.weight` / `layer{i}.bias`, so a checkpoint maps one-to-one onto an
//! `nn.Sequential` of `nn.Linear`s.
//!
//! Initialisation draws from qgail's seeded RNG ([`crate::rng`]) layer by layer, in layer
//! order (weight, then bias), so a seed gives the same network on every machine. Candle's
//! own CPU RNG cannot be seeded and is never used.

use candle_core::{DType, Device, Result as CResult, Tensor, Var};
use candle_nn::VarMap;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::dense::{dense, Epilogue};
use super::init::init_layer;
pub use super::init::{orthogonal, reinit_varmap, Init};
use crate::rng::Rng;

/// Errors building a network; each names the offending field.
#[derive(Debug, Error)]
pub enum NnError {
    #[error("invalid network config: {0}")]
    Config(String),
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
}

/// Hidden-layer non-linearity σ.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    Relu,
    Tanh,
    /// No non-linearity (a linear model).
    Identity,
}

impl std::str::FromStr for Activation {
    type Err = NnError;

    /// `relu`, `tanh` or `identity`.
    fn from_str(s: &str) -> Result<Self, NnError> {
        match s {
            "relu" => Ok(Self::Relu),
            "tanh" => Ok(Self::Tanh),
            "identity" => Ok(Self::Identity),
            _ => Err(NnError::Config(format!(
                "unknown activation `{s}` (known: relu, tanh, identity)"
            ))),
        }
    }
}

impl Activation {
    pub fn apply(self, x: &Tensor) -> CResult<Tensor> {
        match self {
            Activation::Relu => x.relu(),
            Activation::Tanh => super::tanh::tanh(x),
            Activation::Identity => Ok(x.clone()),
        }
    }
}

/// Shape and initialisation of an [`Mlp`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MlpConfig {
    /// Input width.
    pub input: usize,
    /// Hidden widths, e.g. `[64, 64]`; empty for a linear map.
    pub hidden: Vec<usize>,
    /// Output width.
    pub output: usize,
    /// Non-linearity after every hidden layer.
    pub activation: Activation,
    /// Initialisation of the hidden layers.
    pub init: Init,
    /// Initialisation of the output layer.
    pub output_init: Init,
}

impl MlpConfig {
    /// `input → hidden… → output` with tanh and orthogonal initialisation (gain √2, output 1).
    pub fn new(input: usize, hidden: &[usize], output: usize) -> Self {
        Self {
            input,
            hidden: hidden.to_vec(),
            output,
            activation: Activation::Tanh,
            init: Init::Orthogonal {
                gain: std::f64::consts::SQRT_2,
            },
            output_init: Init::Orthogonal { gain: 1.0 },
        }
    }

    pub fn with_activation(mut self, activation: Activation) -> Self {
        self.activation = activation;
        self
    }

    pub fn with_init(mut self, hidden: Init, output: Init) -> Self {
        self.init = hidden;
        self.output_init = output;
        self
    }

    /// Check every width and gain.
    pub fn validate(&self) -> Result<(), NnError> {
        if self.input == 0 {
            return Err(NnError::Config("`input` width must be at least 1".into()));
        }
        if self.output == 0 {
            return Err(NnError::Config("`output` width must be at least 1".into()));
        }
        if let Some(i) = self.hidden.iter().position(|&h| h == 0) {
            return Err(NnError::Config(format!(
                "`hidden[{i}]` width must be at least 1"
            )));
        }
        for (field, init) in [("init", self.init), ("output_init", self.output_init)] {
            match init {
                Init::Orthogonal { gain } if !gain.is_finite() => {
                    return Err(NnError::Config(format!("`{field}` gain must be finite")));
                }
                Init::ScaledUniform { scale } if !scale.is_finite() => {
                    return Err(NnError::Config(format!("`{field}` scale must be finite")));
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// Layer widths including input and output: `[input, hidden…, output]`.
    pub fn widths(&self) -> Vec<usize> {
        let mut w = vec![self.input];
        w.extend(&self.hidden);
        w.push(self.output);
        w
    }

    /// Number of trainable scalars.
    pub fn num_params(&self) -> usize {
        self.widths().windows(2).map(|w| w[0] * w[1] + w[1]).sum()
    }
}

/// A multi-layer perceptron with its variables in a [`VarMap`].
#[derive(Clone)]
pub struct Mlp {
    config: MlpConfig,
    /// `(weight [out, in], bias [out])` per layer.
    layers: Vec<(Var, Var)>,
    varmap: VarMap,
}

impl std::fmt::Debug for Mlp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mlp").field("config", &self.config).finish()
    }
}

impl Mlp {
    /// Build and initialise from `rng` (f32 variables on `device`).
    pub fn new(config: MlpConfig, rng: &mut Rng, device: &Device) -> Result<Self, NnError> {
        config.validate()?;
        let widths = config.widths();
        let n_layers = widths.len() - 1;
        let varmap = VarMap::new();
        let mut layers = Vec::with_capacity(n_layers);
        for (i, w) in widths.windows(2).enumerate() {
            let (fan_in, fan_out) = (w[0], w[1]);
            let init = if i + 1 == n_layers {
                config.output_init
            } else {
                config.init
            };
            let (weight, bias) = init_layer(init, fan_in, fan_out, rng);
            let weight = Var::from_tensor(&Tensor::from_vec(weight, (fan_out, fan_in), device)?)?;
            let bias = Var::from_tensor(&Tensor::from_vec(bias, fan_out, device)?)?;
            {
                let mut data = varmap.data().lock().expect("fresh VarMap lock");
                data.insert(format!("layer{i}.weight"), weight.clone());
                data.insert(format!("layer{i}.bias"), bias.clone());
            }
            layers.push((weight, bias));
        }
        Ok(Self {
            config,
            layers,
            varmap,
        })
    }

    /// Forward pass: `x` is `[B, input]` (f32); returns `[B, output]`.
    pub fn forward(&self, x: &Tensor) -> CResult<Tensor> {
        let last = self.layers.len() - 1;
        let mut h = x.clone();
        for (i, (w, b)) in self.layers.iter().enumerate() {
            let hidden = i < last;
            let epilogue = if hidden && self.config.activation == Activation::Tanh {
                Epilogue::Tanh
            } else {
                Epilogue::Identity
            };
            h = dense(&h, w.as_tensor(), b.as_tensor(), epilogue)?;
            if hidden && self.config.activation == Activation::Relu {
                h = h.relu()?;
            }
        }
        Ok(h)
    }

    pub fn config(&self) -> &MlpConfig {
        &self.config
    }

    /// The variables by name (the same `Var`s the network uses).
    pub fn varmap(&self) -> &VarMap {
        &self.varmap
    }

    /// All variables in layer order: weight0, bias0, weight1, …
    pub fn vars(&self) -> Vec<Var> {
        self.layers
            .iter()
            .flat_map(|(w, b)| [w.clone(), b.clone()])
            .collect()
    }

    /// `(prefix + name, var)` pairs sorted by name, for checkpoints.
    pub fn named_vars(&self, prefix: &str) -> Vec<(String, Var)> {
        let mut out: Vec<(String, Var)> = self
            .varmap
            .data()
            .lock()
            .expect("VarMap lock")
            .iter()
            .map(|(k, v)| (format!("{prefix}{k}"), v.clone()))
            .collect();
        out.sort_by(|a, b| a.0.cmp(&b.0));
        out
    }

    pub fn num_params(&self) -> usize {
        self.config.num_params()
    }
}

/// Convenience: a `[B, d]` f32 tensor from rows of f64 observations.
pub fn rows_to_tensor(rows: &[Vec<f64>], device: &Device) -> CResult<Tensor> {
    let d = rows.first().map_or(0, Vec::len);
    let flat: Vec<f32> = rows
        .iter()
        .flat_map(|r| r.iter().map(|&x| x as f32))
        .collect();
    Tensor::from_vec(flat, (rows.len(), d), device)?.to_dtype(DType::F32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::rng;
    use rand::Rng as _;

    #[test]
    fn forward_shape_and_param_count() -> anyhow::Result<()> {
        let dev = Device::Cpu;
        let cfg = MlpConfig::new(4, &[64, 64], 2).with_activation(Activation::Relu);
        let m = Mlp::new(cfg, &mut rng(0), &dev)?;
        assert_eq!(m.num_params(), 4 * 64 + 64 + 64 * 64 + 64 + 64 * 2 + 2);
        let n: usize = m.vars().iter().map(|v| v.elem_count()).sum();
        assert_eq!(n, m.num_params());
        let y = m.forward(&Tensor::zeros((5, 4), DType::F32, &dev)?)?;
        assert_eq!(y.dims(), &[5, 2]);
        Ok(())
    }

    #[test]
    fn linear_model_matches_hand_computation() -> anyhow::Result<()> {
        let dev = Device::Cpu;
        let cfg = MlpConfig::new(2, &[], 1).with_init(Init::TorchDefault, Init::TorchDefault);
        let m = Mlp::new(cfg, &mut rng(1), &dev)?;
        let w = m.vars()[0].as_tensor().flatten_all()?.to_vec1::<f32>()?;
        let b = m.vars()[1].as_tensor().to_vec1::<f32>()?;
        let y = m
            .forward(&Tensor::new(&[[1.0f32, -2.0]], &dev)?)?
            .to_vec2::<f32>()?;
        assert!((y[0][0] - (w[0] - 2.0 * w[1] + b[0])).abs() < 1e-6);
        // U(−1/√2, 1/√2)
        assert!(w.iter().chain(&b).all(|x| x.abs() <= 1.0 / 2f32.sqrt()));
        Ok(())
    }

    #[test]
    fn init_is_seeded() -> anyhow::Result<()> {
        let dev = Device::Cpu;
        let cfg = MlpConfig::new(3, &[8], 2);
        let a = Mlp::new(cfg.clone(), &mut rng(5), &dev)?;
        let b = Mlp::new(cfg.clone(), &mut rng(5), &dev)?;
        let c = Mlp::new(cfg, &mut rng(6), &dev)?;
        let flat = |m: &Mlp| {
            m.vars()[0]
                .as_tensor()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap()
        };
        assert_eq!(flat(&a), flat(&b));
        assert_ne!(flat(&a), flat(&c));
        Ok(())
    }

    #[test]
    fn scaled_uniform_draws_weights_then_biases_and_scales_them() -> anyhow::Result<()> {
        let dev = Device::Cpu;
        let cfg = MlpConfig::new(4, &[3], 2).with_init(
            Init::ScaledUniform { scale: 1.0 },
            Init::ScaledUniform { scale: 0.1 },
        );
        let m = Mlp::new(cfg, &mut rng(3), &dev)?;
        // The same draws by hand: layer 0 (12 weights, 3 biases), then layer 1 × 0.1.
        let mut r = rng(3);
        let mut draw = |fan_in: f64, scale: f64, n: usize| -> Vec<f32> {
            let b = 1.0 / fan_in.sqrt();
            (0..n)
                .map(|_| (scale * r.random_range(-b..b)) as f32)
                .collect()
        };
        let want = [
            draw(4.0, 1.0, 12),
            draw(4.0, 1.0, 3),
            draw(3.0, 0.1, 6),
            draw(3.0, 0.1, 2),
        ];
        for (v, w) in m.vars().iter().zip(&want) {
            assert_eq!(&v.as_tensor().flatten_all()?.to_vec1::<f32>()?, w);
        }
        assert!(want[2].iter().all(|x| x.abs() < 0.1 / 3f32.sqrt()));
        assert_eq!("tanh".parse::<Activation>()?, Activation::Tanh);
        let err = "gelu".parse::<Activation>().unwrap_err().to_string();
        assert!(
            err.contains("`gelu`") && err.contains("relu, tanh"),
            "{err}"
        );
        Ok(())
    }

    #[test]
    fn bad_config_names_the_field() {
        let err = Mlp::new(MlpConfig::new(4, &[64, 0], 2), &mut rng(0), &Device::Cpu).unwrap_err();
        assert!(err.to_string().contains("hidden[1]"), "{err}");
        let err = Mlp::new(MlpConfig::new(0, &[], 2), &mut rng(0), &Device::Cpu).unwrap_err();
        assert!(err.to_string().contains("input"), "{err}");
    }
}
