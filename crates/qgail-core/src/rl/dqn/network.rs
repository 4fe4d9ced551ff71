//! The Q network of DQN and its checkpoint format.

use std::collections::BTreeMap;
use std::path::Path;

use candle_core::{Device, Tensor, Var};

use super::train::argmax;
use crate::nn::{
    load_mlp_checkpoint, save_checkpoint, Activation, CheckpointError, Init, Mlp, MlpConfig,
    NnError,
};
use crate::policy::{ActionDist, ParamGroup, Policy};
use crate::rng::Rng;

/// The Q network Q(s, ·; θ): a [`crate::nn::Mlp`] with ReLU hidden layers and one linear
/// output per action, initialised with PyTorch's `nn.Linear` default (as Stable-Baselines3's
/// DQN is). Saved as a safetensors checkpoint with tensors `q.layer{i}.weight|bias` and
/// metadata `algo = dqn`, `mlp = <MlpConfig as JSON>`.
#[derive(Clone, Debug)]
pub struct QNetwork {
    mlp: Mlp,
}

impl QNetwork {
    /// A freshly initialised network `obs_dim → hidden… → n_actions`.
    pub fn new(
        obs_dim: usize,
        hidden: &[usize],
        n_actions: usize,
        rng: &mut Rng,
    ) -> Result<Self, NnError> {
        let cfg = MlpConfig::new(obs_dim, hidden, n_actions)
            .with_activation(Activation::Relu)
            .with_init(Init::TorchDefault, Init::TorchDefault);
        Ok(Self {
            mlp: Mlp::new(cfg, rng, &Device::Cpu)?,
        })
    }

    /// Q values `[B, n_actions]` for observations `[B, obs_dim]` (f32).
    pub fn forward(&self, obs: &Tensor) -> candle_core::Result<Tensor> {
        self.mlp.forward(obs)
    }

    /// Q values of one observation.
    pub fn q_values(&self, obs: &[f64]) -> candle_core::Result<Vec<f32>> {
        let x: Vec<f32> = obs.iter().map(|&v| v as f32).collect();
        let x = Tensor::from_vec(x, (1, obs.len()), &Device::Cpu)?;
        self.forward(&x)?.squeeze(0)?.to_vec1::<f32>()
    }

    /// argmax_a Q(obs, a): the greedy (expert) action.
    pub fn greedy_action(&self, obs: &[f64]) -> candle_core::Result<usize> {
        Ok(argmax(&self.q_values(obs)?))
    }

    /// Number of actions (output width).
    pub fn n_actions(&self) -> usize {
        self.mlp.config().output
    }

    /// Observation width (input width).
    pub fn obs_dim(&self) -> usize {
        self.mlp.config().input
    }

    /// The trainable variables, layer by layer (weight, bias).
    pub fn vars(&self) -> Vec<Var> {
        self.mlp.vars()
    }

    /// An independent copy (new variables holding the same values; `Clone` shares them).
    pub fn clone_detached(&self) -> candle_core::Result<Self> {
        let layers = self
            .mlp
            .vars()
            .iter()
            .map(|v| Var::from_tensor(&v.as_tensor().copy()?))
            .collect::<candle_core::Result<Vec<_>>>()?;
        let mut rng = crate::rng::rng(0);
        let mlp = Mlp::new(self.mlp.config().clone(), &mut rng, &Device::Cpu)
            .map_err(|e| candle_core::Error::Msg(e.to_string()))?;
        for (dst, src) in mlp.vars().iter().zip(&layers) {
            dst.set(src.as_tensor())?;
        }
        Ok(Self { mlp })
    }

    /// θ⁻ ← τ θ + (1 − τ) θ⁻ with θ taken from `online` (τ = 1 copies it).
    pub fn soft_update_from(&self, online: &QNetwork, tau: f64) -> candle_core::Result<()> {
        for (mine, theirs) in self.vars().iter().zip(online.vars()) {
            let new = if tau >= 1.0 {
                theirs.as_tensor().copy()?
            } else {
                ((theirs.as_tensor() * tau)? + (mine.as_tensor() * (1.0 - tau))?)?
            };
            mine.set(&new)?;
        }
        Ok(())
    }

    /// Checkpoint entries: tensors `q.layer{i}.weight|bias` and the metadata `algo = dqn`,
    /// `mlp = <MlpConfig JSON>` that [`QNetwork::load`] needs.
    pub fn checkpoint_entries(&self) -> (Vec<(String, Var)>, BTreeMap<String, String>) {
        let meta = BTreeMap::from([
            ("algo".to_string(), "dqn".to_string()),
            (
                "mlp".to_string(),
                serde_json::to_string(self.mlp.config()).expect("MlpConfig serialises"),
            ),
        ]);
        (self.mlp.named_vars("q."), meta)
    }

    /// Save atomically to a safetensors file, with `extra` metadata (e.g. env id, seed).
    pub fn save(
        &self,
        path: &Path,
        extra: &BTreeMap<String, String>,
    ) -> Result<(), CheckpointError> {
        let (vars, mut meta) = self.checkpoint_entries();
        meta.extend(extra.iter().map(|(k, v)| (k.clone(), v.clone())));
        save_checkpoint(path, &vars, &meta)
    }

    /// Load a network written by [`QNetwork::save`].
    pub fn load(path: &Path) -> Result<Self, CheckpointError> {
        let (ckpt, cfg) = load_mlp_checkpoint(path, "dqn", "a DQN Q network", &Device::Cpu)?;
        let format = |reason: String| CheckpointError::Format {
            path: path.to_path_buf(),
            reason,
        };
        let mlp = Mlp::new(cfg, &mut crate::rng::rng(0), &Device::Cpu)
            .map_err(|e| format(e.to_string()))?;
        ckpt.restore(&mlp.named_vars("q."))?;
        Ok(Self { mlp })
    }
}

/// As a [`Policy`], the Q network is a categorical distribution with the Q values as logits:
/// its [`ActionDist::mode`] is the greedy DQN action (what the expert records), while
/// sampling from it would be Boltzmann exploration at temperature 1, not ε-greedy.
impl Policy for QNetwork {
    fn dist(&self, obs: &Tensor) -> candle_core::Result<ActionDist> {
        Ok(ActionDist::Categorical {
            logits: self.forward(obs)?,
        })
    }

    fn param_groups(&self) -> Vec<ParamGroup> {
        vec![ParamGroup::new("q", self.vars())]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::envs::Action;
    #[test]
    fn target_copy_is_independent_and_soft_update_mixes() -> candle_core::Result<()> {
        let mut rng = crate::rng::rng(1);
        let online = QNetwork::new(3, &[8], 2, &mut rng).unwrap();
        let target = online.clone_detached()?;
        let obs = [0.1, -0.2, 0.3];
        assert_eq!(online.q_values(&obs)?, target.q_values(&obs)?);
        let w = &online.vars()[0];
        w.set(&(w.as_tensor() + 1.0)?)?;
        assert_ne!(online.q_values(&obs)?, target.q_values(&obs)?);
        let before = target.vars()[0].as_tensor().to_vec2::<f32>()?;
        target.soft_update_from(&online, 0.25)?;
        let after = target.vars()[0].as_tensor().to_vec2::<f32>()?;
        // θ⁻ ← 0.25 (θ⁻ + 1) + 0.75 θ⁻ = θ⁻ + 0.25.
        assert!((after[0][0] - before[0][0] - 0.25).abs() < 1e-6);
        target.soft_update_from(&online, 1.0)?;
        assert_eq!(online.q_values(&obs)?, target.q_values(&obs)?);
        Ok(())
    }

    #[test]
    fn policy_mode_is_the_greedy_action() -> candle_core::Result<()> {
        let net = QNetwork::new(2, &[8], 3, &mut crate::rng::rng(5)).unwrap();
        let rows = [[-0.5f32, 0.01], [0.2, -0.03], [-1.0, 0.0]];
        let obs = Tensor::new(&rows, &Device::Cpu)?;
        let modes = net.dist(&obs)?.mode()?;
        for (row, mode) in rows.iter().zip(modes) {
            let greedy = net.greedy_action(&[row[0] as f64, row[1] as f64])?;
            assert_eq!(mode, Action::Discrete(greedy));
        }
        assert_eq!(net.num_params(), (2 * 8 + 8) + (8 * 3 + 3));
        Ok(())
    }

    #[test]
    fn checkpoint_round_trip_and_wrong_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("q.safetensors");
        let net = QNetwork::new(2, &[16, 16], 3, &mut crate::rng::rng(4)).unwrap();
        let meta = BTreeMap::from([("env".to_string(), "MountainCar-v0".to_string())]);
        net.save(&path, &meta).unwrap();
        let back = QNetwork::load(&path).unwrap();
        let obs = [-0.5, 0.01];
        assert_eq!(net.q_values(&obs).unwrap(), back.q_values(&obs).unwrap());
        assert_eq!((back.obs_dim(), back.n_actions()), (2, 3));
        std::fs::write(&path, b"not a checkpoint").unwrap();
        assert!(QNetwork::load(&path)
            .unwrap_err()
            .to_string()
            .contains("not a valid safetensors"));
    }
}
