//! A trained run reopened as a quantum policy's parts, ready for export or a noisy device.

use std::path::Path;

use anyhow::{Context, Result};
use candle_core::Device;
use rand::Rng as _;

use qgail_core::envs::Env;
use qgail_core::gail::algorithm::streams;
use qgail_core::gail::build::{mlp, quantum_config};
use qgail_core::gail::config::{GailConfig, PolicyKind};
use qgail_core::gail::trained::TrainedRun;
use qgail_core::noise::{NoiseModel, Simulation};
use qgail_core::policy::export::QuantumParts;
use qgail_core::policy::noisy::NoisyPolicy;
use qgail_core::policy::Policy;
use qgail_core::rl::episodes::{run_episodes, Episode, EpisodeOptions};

/// The run's policy is not a quantum one.
#[derive(Debug, thiserror::Error)]
#[error("{dir}: policy.kind = \"mlp\" has no circuit to export or to run on a noisy device (QC and CQC runs do)")]
pub struct NotQuantum {
    pub dir: String,
}

/// A QC or CQC run with its policy's [`QuantumParts`].
pub struct QuantumRun {
    pub run: TrainedRun,
    pub parts: QuantumParts,
}

impl QuantumRun {
    /// Open `path` ([`TrainedRun::open`]) and take its policy apart; an MLP run is refused
    /// with [`NotQuantum`].
    pub fn open(path: &Path) -> Result<Self> {
        let run = TrainedRun::open(path)?;
        let cfg = &run.cfg;
        let p = &cfg.policy;
        if p.kind == PolicyKind::Mlp {
            return Err(NotQuantum {
                dir: path.display().to_string(),
            }
            .into());
        }
        let task = qgail_core::tasks::task(&cfg.env)?;
        let obs_dim = task.observation_space().dim();
        let qubits = if p.qubits == 0 { obs_dim } else { p.qubits };
        let qc = quantum_config(cfg, qubits, &task.action_space(), 0);
        // The architecture only: QuantumParts::new overwrites the weights with the run's.
        let pre = match p.kind {
            PolicyKind::Cqc => Some(mlp(
                obs_dim,
                &p.hidden,
                qubits,
                p.activation,
                1.0,
                &mut qgail_core::rng::rng(0),
                &Device::Cpu,
            )?),
            _ => None,
        };
        let parts = QuantumParts::new(&qc, pre, &run.policy.param_groups())
            .with_context(|| format!("{}: taking the quantum policy apart", path.display()))?;
        Ok(Self { run, parts })
    }

    /// The policy on a device with `model` and `sim`.
    pub fn noisy(&self, model: NoiseModel, sim: Simulation) -> NoisyPolicy {
        NoisyPolicy::new(self.parts.clone(), model, sim)
    }

    /// `episodes` evaluation episodes of `policy` on the run's task from `seed`.
    pub fn episodes(
        &self,
        policy: &dyn Policy,
        episodes: usize,
        seed: u64,
        deterministic: bool,
    ) -> Result<Vec<Episode>> {
        evaluate(&self.run.cfg, policy, episodes, seed, deterministic)
    }
}

/// The seed of a run's final evaluation (so evaluating with it repeats `summary.json`).
pub fn final_eval_seed(cfg: &GailConfig) -> u64 {
    qgail_core::rng::stream(cfg.seed, streams::FINAL_EVAL).random()
}

/// `episodes` episodes of `policy` on `cfg.env` (recording nothing).
pub fn evaluate(
    cfg: &GailConfig,
    policy: &dyn Policy,
    episodes: usize,
    seed: u64,
    deterministic: bool,
) -> Result<Vec<Episode>> {
    let make = || -> Result<Box<dyn Env>, qgail_core::envs::EnvError> {
        qgail_core::tasks::make(&cfg.env)
    };
    let opts = EpisodeOptions {
        episodes,
        seed,
        deterministic,
        record: false,
    };
    Ok(run_episodes(&make, policy, &opts)?)
}
