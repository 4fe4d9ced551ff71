//! The classical MLP policy: categorical (softmax over logits) for discrete action spaces and
//! a diagonal Gaussian with a trainable, state-independent log-std for continuous ones.
//!
//! These are the classical counterparts of eq 6–7: the MLP plays the role of the weighted
//! observables ⟨O_a⟩. One type serves every algorithm (the PPO and A3C+PPO experts, classical
//! GAIL, the CQC front end's siblings); [`MlpInit`] picks how the weights are drawn. Either way
//! the output layer starts small, so the initial policy is close to uniform (categorical) or
//! centred (Gaussian), as CleanRL does.
//!
//! Parameter groups: `mlp` (the network) and, for a Gaussian, `log_std`.

use std::collections::BTreeMap;
use std::path::Path;

use candle_core::{Device, Result as CResult, Tensor, Var};
use serde::{Deserialize, Serialize};

use super::{ActionDist, ParamGroup, Policy};
use crate::envs::Space;
use crate::nn::{Activation, CheckpointError, Init, Mlp, MlpConfig, NnError};
use crate::rng::Rng;

/// How an [`MlpPolicy`]'s layers are initialised.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MlpInit {
    /// CleanRL / SB3: orthogonal weights, gain √2 for hidden layers and 0.01 for the head,
    /// zero biases (the PPO and A3C+PPO experts).
    #[default]
    Orthogonal,
    /// PyTorch's U(±1/√fan_in) for hidden layers and 0.01 × that for the head (the (Q)GAIL
    /// networks, [`Init::ScaledUniform`]).
    Uniform,
}

impl MlpInit {
    /// `(hidden, output)` initialisers with the output layer scaled by `out_scale`.
    pub fn layers(self, out_scale: f64) -> (Init, Init) {
        match self {
            Self::Orthogonal => (
                Init::Orthogonal {
                    gain: std::f64::consts::SQRT_2,
                },
                Init::Orthogonal { gain: out_scale },
            ),
            Self::Uniform => (
                Init::ScaledUniform { scale: 1.0 },
                Init::ScaledUniform { scale: out_scale },
            ),
        }
    }
}

/// Architecture of an [`MlpPolicy`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MlpPolicyConfig {
    /// Hidden widths of the network.
    pub hidden: Vec<usize>,
    pub activation: Activation,
    /// Initial log standard deviation of a Gaussian policy (ignored for discrete actions).
    pub init_log_std: f64,
    pub init: MlpInit,
}

impl Default for MlpPolicyConfig {
    fn default() -> Self {
        Self {
            hidden: vec![64, 64],
            activation: Activation::Tanh,
            init_log_std: 0.0,
            init: MlpInit::Orthogonal,
        }
    }
}

/// What a saved policy needs to be rebuilt: the spaces it acts in and its architecture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct SavedShape {
    obs_dim: usize,
    /// Discrete choices, or the dimensions of a Gaussian.
    n_actions: usize,
    gaussian: bool,
    config: MlpPolicyConfig,
}

/// An MLP policy for a discrete or a continuous action space.
#[derive(Clone, Debug)]
pub struct MlpPolicy {
    net: Mlp,
    /// `Some` for a Gaussian policy.
    log_std: Option<Var>,
    shape_meta: String,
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
        let (hidden, head) = config.init.layers(0.01);
        let mlp_config = MlpConfig::new(obs_dim, &config.hidden, out)
            .with_activation(config.activation)
            .with_init(hidden, head);
        let net = Mlp::new(mlp_config, rng, device)?;
        let gaussian = matches!(action_space, Space::Box { .. });
        let log_std = if gaussian {
            if !config.init_log_std.is_finite() {
                return Err(NnError::Config("`init_log_std` must be finite".into()));
            }
            Some(Var::from_tensor(&Tensor::full(
                config.init_log_std as f32,
                out,
                device,
            )?)?)
        } else {
            None
        };
        let shape = SavedShape {
            obs_dim,
            n_actions: out,
            gaussian,
            config: config.clone(),
        };
        let shape_meta = serde_json::to_string(&shape).expect("plain data serialises");
        Ok(Self {
            net,
            log_std,
            shape_meta,
        })
    }

    pub fn net(&self) -> &Mlp {
        &self.net
    }

    /// The trainable log σ of a Gaussian policy.
    pub fn log_std(&self) -> Option<&Var> {
        self.log_std.as_ref()
    }

    /// Variables by checkpoint name: `actor.layer{i}.weight|bias` and, for a Gaussian, `log_std`.
    pub fn named_vars(&self) -> Vec<(String, Var)> {
        let mut vars = self.net.named_vars("actor.");
        if let Some(ls) = &self.log_std {
            vars.push(("log_std".into(), ls.clone()));
        }
        vars
    }

    /// Write the policy to `path` (safetensors) with `meta` and its own shape, so
    /// [`MlpPolicy::load`] rebuilds it without knowing how it was trained.
    pub fn save(
        &self,
        path: &Path,
        meta: &BTreeMap<String, String>,
    ) -> Result<(), CheckpointError> {
        let mut meta = meta.clone();
        meta.insert("mlp_policy".into(), self.shape_meta.clone());
        crate::nn::save_checkpoint(path, &self.named_vars(), &meta)
    }

    /// Read a policy written by [`MlpPolicy::save`], with the file's metadata.
    pub fn load(path: &Path) -> Result<(Self, BTreeMap<String, String>), CheckpointError> {
        let dev = Device::Cpu;
        let ck = crate::nn::load_checkpoint(path, &dev)?;
        let format = |reason: String| CheckpointError::Format {
            path: path.to_path_buf(),
            reason,
        };
        let shape: SavedShape = serde_json::from_str(ck.meta("mlp_policy")?)
            .map_err(|e| format(format!("metadata `mlp_policy` is not a policy shape: {e}")))?;
        let space = if shape.gaussian {
            Space::Box {
                low: vec![f64::NEG_INFINITY; shape.n_actions],
                high: vec![f64::INFINITY; shape.n_actions],
            }
        } else {
            Space::Discrete { n: shape.n_actions }
        };
        let policy = Self::new(
            shape.obs_dim,
            &space,
            &shape.config,
            &mut crate::rng::rng(0),
            &dev,
        )
        .map_err(|e| format(e.to_string()))?;
        ck.restore(&policy.named_vars())?;
        Ok((policy, ck.metadata))
    }

    /// An independent copy (new variables; `Clone` shares them).
    pub fn deep_copy(&self) -> CResult<Self> {
        let net = Mlp::new(
            self.net.config().clone(),
            &mut crate::rng::rng(0),
            &Device::Cpu,
        )
        .map_err(|e| candle_core::Error::Msg(e.to_string()))?;
        for (dst, src) in net.vars().iter().zip(self.net.vars()) {
            dst.set(&src.as_tensor().copy()?)?;
        }
        let log_std = match &self.log_std {
            Some(ls) => Some(Var::from_tensor(&ls.as_tensor().copy()?)?),
            None => None,
        };
        Ok(Self {
            net,
            log_std,
            shape_meta: self.shape_meta.clone(),
        })
    }
}

impl Policy for MlpPolicy {
    fn dist(&self, obs: &Tensor) -> CResult<ActionDist> {
        let out = self.net.forward(obs)?;
        Ok(match &self.log_std {
            None => ActionDist::Categorical { logits: out },
            Some(ls) => ActionDist::Gaussian {
                mean: out,
                log_std: ls.as_tensor().clone(),
            },
        })
    }

    /// `mlp` (the network) and, for a Gaussian, `log_std`.
    fn param_groups(&self) -> Vec<ParamGroup> {
        let mut groups = vec![ParamGroup::new("mlp", self.net.vars())];
        if let Some(ls) = &self.log_std {
            groups.push(ParamGroup::new("log_std", vec![ls.clone()]));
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
    fn categorical_starts_near_uniform_with_either_init() -> anyhow::Result<()> {
        let dev = Device::Cpu;
        for init in [MlpInit::Orthogonal, MlpInit::Uniform] {
            let cfg = MlpPolicyConfig {
                init,
                ..Default::default()
            };
            let p = MlpPolicy::new(4, &Space::Discrete { n: 2 }, &cfg, &mut rng(0), &dev)?;
            let obs = Tensor::new(&[[0.1f32, -0.2, 0.03, 0.5]], &dev)?;
            let h = p.dist(&obs)?.entropy()?.to_vec1::<f32>()?[0];
            assert!((h - 2f32.ln()).abs() < 1e-3, "{init:?}: {h}");
            assert_eq!(p.param_groups().len(), 1);
            assert_eq!(p.num_params(), 4 * 64 + 64 + 64 * 64 + 64 + 64 * 2 + 2);
        }
        Ok(())
    }

    #[test]
    fn gaussian_has_trainable_log_std_and_saves_and_loads() -> anyhow::Result<()> {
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
            ["mlp", "log_std"]
        );
        let obs = Tensor::zeros((2, 8), DType::F32, &dev)?;
        let a = Tensor::zeros((2, 3), DType::F32, &dev)?;
        let g = p.dist(&obs)?.log_prob(&a)?.sum_all()?.backward()?;
        assert!(g.get(groups[1].vars[0].as_tensor()).is_some());

        let dir = tempfile::tempdir()?;
        let path = dir.path().join("p.safetensors");
        p.save(&path, &BTreeMap::from([("env_id".into(), "x".into())]))?;
        let (back, meta) = MlpPolicy::load(&path)?;
        assert_eq!(meta["env_id"], "x");
        let obs = Tensor::new(&[[0.3f32, -0.1, 0.2, 0.0, 1.0, -1.0, 0.5, 0.25]], &dev)?;
        let (ActionDist::Gaussian { mean: m1, .. }, ActionDist::Gaussian { mean: m2, .. }) =
            (p.dist(&obs)?, back.dist(&obs)?)
        else {
            panic!("Gaussian policies")
        };
        assert_eq!(m1.to_vec2::<f32>()?, m2.to_vec2::<f32>()?);
        let copy = p.deep_copy()?;
        copy.log_std()
            .unwrap()
            .set(&Tensor::zeros(3, DType::F32, &dev)?)?;
        assert_eq!(
            p.log_std().unwrap().as_tensor().to_vec1::<f32>()?,
            [-0.5; 3]
        );
        Ok(())
    }
}
