//! A trained run reopened as its quantum policy's parts ([`QuantumParts`]): what every
//! front end needs to take a QC or CQC policy to a device — the bound OpenQASM export,
//! the policy under a noise model, and evaluations of either on the run's task.

use std::path::Path;

use anyhow::{Context, Result};
use candle_core::Device;

use super::build::{mlp, quantum_config};
use super::config::PolicyKind;
use super::run::evaluate_seeded;
use super::trained::TrainedRun;
use crate::failure::BadInput;
use crate::noise::{NoiseModel, Simulation};
use crate::policy::export::QuantumParts;
use crate::policy::noisy::NoisyPolicy;
use crate::policy::Policy;
use crate::rl::episodes::Episode;

/// The run's policy is not a quantum one (a usage error: the command needs a QC or CQC run).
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
    /// Open `path` ([`TrainedRun::open`]: the policy the run reports) and take its policy
    /// apart; an MLP run is refused with [`NotQuantum`].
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
        let task = crate::tasks::task(&cfg.env)?;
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
                &mut crate::rng::rng(0),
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
        evaluate_seeded(&self.run.cfg, policy, episodes, seed, deterministic)
    }

    /// The circuit bound to one observation as OpenQASM 2.0 with its header
    /// ([`QuantumParts::bound_qasm`]), titled by the task, the policy's kind, the run and
    /// which of its policies it is; `what` names the observation in an error.
    pub fn qasm(&self, obs: &[f64], what: &str) -> Result<String> {
        let dim = self.parts.obs_dim();
        if obs.len() != dim {
            return Err(BadInput::new(format!(
                "{what}: {} entries, the policy reads {dim}",
                obs.len()
            ))
            .into());
        }
        let cfg = &self.run.cfg;
        let title = format!(
            "{} {} policy of run {} ({})",
            cfg.env,
            format!("{:?}", cfg.policy.kind).to_lowercase(),
            self.run.dir.path.display(),
            self.run.policy_description()
        );
        self.parts
            .bound_qasm(obs, &title)
            .with_context(|| what.to_string())
    }
}
