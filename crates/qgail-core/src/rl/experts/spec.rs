//! What every expert shares: the request ([`ExpertSpec`]), what training hands back
//! ([`Trained`]), and the small helpers of the per-algorithm files.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};

use crate::envs::{Env, EnvError};
use crate::policy::Policy;
use crate::rl::episodes::Episode;

/// Which expert to build.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ExpertAlgo {
    /// PPO (CartPole-v1, Acrobot-v1; the paper's choice for them).
    Ppo,
    /// DQN (MountainCar-v0).
    Dqn,
    /// Parallel-worker PPO (the paper's "A3C+PPO", quantum sensor).
    A3cPpo,
    /// Follow the GRAPE optimal controls (quantum sensor only).
    Grape,
}

impl ExpertAlgo {
    /// Every algorithm, in the order the command line lists them.
    pub const ALL: [Self; 4] = [Self::Ppo, Self::Dqn, Self::A3cPpo, Self::Grape];

    /// The name used in presets, file names and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ppo => "ppo",
            Self::Dqn => "dqn",
            Self::A3cPpo => "a3c-ppo",
            Self::Grape => "grape",
        }
    }

    /// The expert the paper uses for a task (section 5, table D1).
    pub fn paper_choice(env_id: &str) -> Self {
        match env_id {
            "MountainCar-v0" => Self::Dqn,
            id if crate::tasks::is_sensor(id) => Self::A3cPpo,
            _ => Self::Ppo,
        }
    }
}

/// What to record.
#[derive(Clone, Debug, PartialEq)]
pub struct ExpertSpec {
    /// Task id (see [`crate::tasks::ids`]).
    pub env: String,
    pub algo: ExpertAlgo,
    /// Episodes to record.
    pub episodes: usize,
    /// Output demonstrations file (`.npz`); the other outputs go beside it.
    pub out: PathBuf,
    /// Seed of training and recording.
    pub seed: u64,
    /// Load this expert checkpoint instead of training.
    pub from: Option<PathBuf>,
    /// Hyperparameter overrides `key=value` of the algorithm's preset (`preset=NAME` picks
    /// the preset for DQN and A3C+PPO).
    pub sets: Vec<String>,
    /// Sensor reward options `key=value` (eq 33) for training and recording.
    pub env_set: Vec<String>,
    /// Record sampled actions instead of the deterministic (argmax / mean) ones.
    pub stochastic: bool,
}

/// A long-running step's progress: `(position, length, message)`.
pub type Progress<'a> = &'a mut dyn FnMut(u64, u64, &str);

/// What an expert produced before recording.
pub struct Trained {
    /// The policy to record (None: the episodes are already recorded, GRAPE).
    pub policy: Option<Box<dyn Policy>>,
    pub episodes: Vec<Episode>,
    pub train_wall_seconds: f64,
    pub train_env_steps: u64,
    /// `(env_steps, wall_seconds)` when the training target was first reached.
    pub reached_target: Option<(u64, f64)>,
    /// Extra summary fields (e.g. the sensor's final QFI).
    pub extra: serde_json::Map<String, serde_json::Value>,
}

impl Trained {
    /// A policy loaded from a checkpoint: nothing was trained.
    pub fn loaded(policy: Box<dyn Policy>) -> Self {
        Self {
            policy: Some(policy),
            episodes: Vec::new(),
            train_wall_seconds: 0.0,
            train_env_steps: 0,
            reached_target: None,
            extra: Default::default(),
        }
    }
}

/// `FILE.npz` → `FILE.<ext>`.
pub fn sibling(out: &Path, ext: &str) -> PathBuf {
    out.with_extension(ext)
}

/// The expert models are small: candle's matmuls are faster without a thread pool (and much
/// faster on a loaded machine). A `RAYON_NUM_THREADS` set by the user wins.
pub fn single_threaded_matmuls() {
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        std::env::set_var("RAYON_NUM_THREADS", "1");
    }
}

/// Fail before any training if `out` cannot be written: a directory, or a parent that
/// cannot be created or written to ([`crate::output::check`]; the parent is created here).
pub fn check_output(out: &Path) -> anyhow::Result<()> {
    if let crate::output::Target::File(file) = crate::output::resolve(out)
        .unwrap_or_else(|_| crate::output::Target::File(out.to_path_buf()))
    {
        if let Some(dir) = file
            .parent()
            .filter(|d| !d.as_os_str().is_empty() && !d.exists())
        {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
        }
    }
    crate::output::check("--out", out, None)
}

/// The task's environment with the spec's reward options.
pub fn env_maker(spec: &ExpertSpec) -> impl Fn() -> Result<Box<dyn Env>, EnvError> + '_ {
    move || crate::tasks::make_with(&spec.env, &spec.env_set)
}

/// `preset=NAME` picks a preset (removed from the overrides); `default` otherwise.
pub fn split_preset(sets: &[String], default: &str) -> (String, Vec<String>) {
    let mut preset = default.to_string();
    let mut rest = Vec::new();
    for s in sets {
        match s.split_once('=') {
            Some(("preset", v)) => preset = v.trim().trim_matches('"').to_string(),
            _ => rest.push(s.clone()),
        }
    }
    (preset, rest)
}

/// `base` with the `key=value` overrides (the shared parser of [`crate::overrides`]).
pub fn overridden<T: Serialize + serde::de::DeserializeOwned>(
    base: &T,
    sets: &[String],
) -> anyhow::Result<T> {
    Ok(crate::overrides::apply(base, toml::Table::new(), sets)?)
}

/// The checkpoint at `path` must have been written for `env`.
pub fn check_checkpoint_env(
    meta: &std::collections::BTreeMap<String, String>,
    path: &Path,
    env: &str,
) -> anyhow::Result<()> {
    let ck_env = meta
        .get("env_id")
        .with_context(|| format!("{}: checkpoint has no `env_id`", path.display()))?;
    if ck_env != env {
        bail!(crate::failure::BadInput(format!(
            "{}: checkpoint is for `{ck_env}`, not `{env}`",
            path.display()
        )));
    }
    Ok(())
}

/// A CSV writer for `FILE.metrics.csv`.
pub fn metrics_writer(out: &Path) -> anyhow::Result<csv::Writer<std::fs::File>> {
    let path = sibling(out, "metrics.csv");
    csv::Writer::from_path(&path).with_context(|| format!("creating {}", path.display()))
}
