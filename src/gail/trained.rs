//! The two ends of a run that every front end shares (the CLI, the Python package, the
//! noise studies): getting a config's expert pairs ready before a run, and reopening a
//! finished (or interrupted) run with its trained policy.

use std::path::Path;

use anyhow::{Context, Result};
use candle_core::Device;

use super::algorithm::streams;
use super::build::build_policy;
use super::config::GailConfig;
use super::expert::{ensure_expert, load_expert, ExpertData};
use super::run_dir::{CheckpointMeta, RunDir};
use super::state::load_policy;
use crate::policy::Policy;
use crate::rl::experts::Progress;

/// The config's expert demonstrations as pairs, recorded first if the file is missing
/// (`progress` sees that recording).
pub fn prepare_expert(cfg: &GailConfig, progress: Progress<'_>) -> Result<ExpertData> {
    ensure_expert(cfg, progress)?;
    let probe = crate::tasks::make(&cfg.env)?;
    load_expert(
        Path::new(&cfg.expert),
        &cfg.env,
        probe.observation_space().dim(),
        &probe.action_space(),
        cfg.expert_episodes,
        cfg.disc.absorbing,
    )
}

/// A run directory reopened with its config and the policy of its last checkpoint.
pub struct TrainedRun {
    pub dir: RunDir,
    pub cfg: GailConfig,
    pub policy: Box<dyn Policy>,
    /// The checkpoint's training progress (iteration, steps, time to target…).
    pub meta: CheckpointMeta,
}

impl TrainedRun {
    /// Open `path` and rebuild its policy from `checkpoint.safetensors`.
    pub fn open(path: &Path) -> Result<Self> {
        let dir = RunDir::open(path)?;
        let cfg = dir.read_config()?;
        let (ckpt, meta) = dir.load_checkpoint()?;
        let probe = crate::tasks::make(&cfg.env)?;
        let mut rng = crate::rng::stream(cfg.seed, streams::POLICY_INIT);
        let policy = build_policy(
            &cfg,
            probe.observation_space().dim(),
            &probe.action_space(),
            &mut rng,
            &Device::Cpu,
        )?;
        load_policy(policy.as_ref(), &|k| ckpt.get(k).cloned()).with_context(|| {
            format!("{}: loading the policy from the checkpoint", path.display())
        })?;
        Ok(Self {
            dir,
            cfg,
            policy,
            meta,
        })
    }
}
