//! Run directories: `runs/<env>__<algo>__<seed>__<unix-time>/` with
//!
//! - `config.toml`: the resolved configuration (preset + `--set` + `--seed`);
//! - `metrics.csv`: one row per iteration ([`MetricsRow`], plus one `grad_norm_<group>`
//!   column per parameter group);
//! - `checkpoint.safetensors`: weights, optimizer moments and step counts, and a JSON
//!   metadata entry `gail` (iteration, env steps, RNG position), written by
//!   [`crate::nn::checkpoint`] to a temporary file and renamed, so a killed run always
//!   leaves the last complete checkpoint;
//! - `grad_steps.csv` with `log_grad_steps`: every minibatch step's gradient norms
//!   ([`grad_steps`]);
//! - `summary.json` ([`Summary`]) and `learning_curve.png` at the end.
//!
//! - `run.lock` while a process writes the directory ([`lock`]): a second writer stops at
//!   once with a message naming the holder's pid.
//!
//! `train --resume DIR` reopens the directory, truncates `metrics.csv` to the
//! checkpoint's iteration (rows written after the last checkpoint are replayed; a missing
//! or shorter file is an error, [`metrics`]) and goes on.
//!
//! Integrity: besides the checksum every checkpoint carries ([`crate::nn::checkpoint`]),
//! the run's checkpoint records the hash of the config it was trained with
//! ([`config_hash`]: every key except those that only say how long, how often and how to
//! measure, [`UNHASHED_KEYS`]), and loading refuses a checkpoint of another config.
//! Checkpoints without the hash (earlier versions) load with a warning.
//!
//! Every method that writes the directory takes its lock first ([`RunDir::lock`]); the
//! lock lives as long as any clone of the [`RunDir`] or its [`MetricsWriter`].

pub mod events;
pub mod grad_steps;
mod hash;
pub mod lock;
pub mod metrics;
mod parent;
mod selected;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use anyhow::{bail, Context, Result};
use candle_core::{Device, Tensor};
use serde::{Deserialize, Serialize};

use super::bc::BcStats;
use super::config::GailConfig;
use super::select::SelectedMeta;
pub use crate::gail::resources::QuantumResources;
use crate::nn::checkpoint::{load_checkpoint, save_tensors, Checkpoint};
pub use hash::{config_hash, UNHASHED_KEYS};
pub use lock::{RunLock, LOCK};
pub use metrics::{read_metrics, MetricsRow, MetricsWriter};
pub use parent::Parent;
pub use selected::PolicyEval;

/// File names inside a run directory.
pub const CONFIG: &str = "config.toml";
pub const METRICS: &str = "metrics.csv";
pub const CHECKPOINT: &str = "checkpoint.safetensors";
pub const SUMMARY: &str = "summary.json";
pub const CURVE: &str = "learning_curve.png";
/// Safetensors metadata key of the [`CheckpointMeta`] JSON.
const META_KEY: &str = "gail";
/// Safetensors metadata key of the [`config_hash`] of the run's config.
pub const CONFIG_HASH_KEY: &str = "qgail.config_hash";
/// A path that holds no run (no `config.toml`): what a front end reports as "not found"
/// (Python's `FileNotFoundError`).
#[derive(Debug, thiserror::Error)]
#[error("{} is not a run directory (no config.toml)", path.display())]
pub struct NotARunDir {
    pub path: PathBuf,
}

/// What `summary.json` holds.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub env: String,
    pub algo: String,
    pub seed: u64,
    pub policy: String,
    /// Final mean true return over `final_eval_episodes` evaluation episodes.
    pub mean_return: f64,
    pub std_return: f64,
    pub eval_episodes: usize,
    /// Final mean QFI of the evaluation episodes (sensor only).
    pub final_qfi: Option<f64>,
    /// Scalar parameters per group (policy groups, `value`, `disc`).
    pub param_counts: BTreeMap<String, usize>,
    pub policy_params: usize,
    pub iterations: usize,
    pub env_steps: u64,
    pub wall_seconds: f64,
    pub target: f64,
    /// First periodic evaluation at or above `target`.
    pub seconds_to_target: Option<f64>,
    pub steps_to_target: Option<u64>,
    pub iteration_to_target: Option<usize>,
    /// The behaviour-cloning warm start, when `bc.epochs > 0`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bc: Option<BcStats>,
    /// The policy the evaluation above is of: `last` (after the final iteration) or
    /// `selected` (`select = "expert-nll"`; [`crate::gail::select`]).
    #[serde(default = "last")]
    pub checkpoint: String,
    /// When `selected`: its iteration and expert fit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub selected: Option<SelectedMeta>,
    /// When `selected`: the last policy's final evaluation, for comparison.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub last_policy: Option<PolicyEval>,
    /// The run was stopped before `iterations` by its front end (a callback; see
    /// [`crate::gail::stop`]): not a reportable result; its checkpoint resumes it.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub stopped_early: bool,
    /// The run stopped at its device budget (`budget_circuits`) before `iterations`: a
    /// finished run of its budget.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub stopped_at_budget: bool,
    /// A run under `policy.noise`: the device and what it spent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quantum: Option<QuantumResources>,
    /// A fine-tuned run (`gail::finetune`): the run it started from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parent: Option<Parent>,
}

fn last() -> String {
    "last".into()
}

/// Training progress stored with a checkpoint.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CheckpointMeta {
    /// Iterations completed.
    pub iteration: usize,
    pub env_steps: u64,
    pub wall_s: f64,
    /// Seed bytes, stream and word position of the training RNG.
    pub rng: (Vec<u8>, u64, u128),
    pub seconds_to_target: Option<f64>,
    pub steps_to_target: Option<u64>,
    pub iteration_to_target: Option<usize>,
    /// The behaviour-cloning warm start (run before iteration 1, so kept for the summary).
    #[serde(default)]
    pub bc: Option<BcStats>,
    /// Everything else the next iteration depends on (environments, RNG streams), as
    /// `gail::state::ResumeState` JSON; `null` in checkpoints of older versions.
    #[serde(default)]
    pub state: serde_json::Value,
    /// The policy selected so far (`select = "expert-nll"`).
    #[serde(default)]
    pub selected: Option<SelectedMeta>,
}

/// A run directory on disk. Clones share one lock.
#[derive(Clone, Debug)]
pub struct RunDir {
    pub path: PathBuf,
    lock: Arc<Mutex<Option<Arc<RunLock>>>>,
}

impl RunDir {
    /// Create `parent/<env>__<algo>__<seed>__<unix-time>/` (a numeric suffix avoids clashes
    /// when two runs start in the same second).
    pub fn create(parent: &Path, env: &str, algo: &str, seed: u64) -> Result<Self> {
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)?
            .as_secs();
        std::fs::create_dir_all(parent)
            .with_context(|| format!("cannot create {}", parent.display()))?;
        // A registered task's id may hold `:` (`gym:Pendulum-v1`), awkward in a path.
        let base = format!("{}__{algo}__{seed}__{now}", env.replace(':', "_"));
        for k in 0..1000 {
            let name = if k == 0 {
                base.clone()
            } else {
                format!("{base}_{k}")
            };
            let path = parent.join(name);
            match std::fs::create_dir(&path) {
                Ok(()) => {
                    let run = Self::at(path);
                    run.lock()?;
                    return Ok(run);
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => {
                    return Err(e).with_context(|| format!("cannot create {}", path.display()))
                }
            }
        }
        bail!(
            "cannot find a free run directory name under {}",
            parent.display()
        )
    }

    /// Open an existing run directory (for `--resume` and `eval`); a path without a
    /// `config.toml` is a [`NotARunDir`] error.
    pub fn open(path: &Path) -> Result<Self> {
        if !path.join(CONFIG).is_file() {
            return Err(NotARunDir {
                path: path.to_path_buf(),
            }
            .into());
        }
        Ok(Self::at(path.to_path_buf()))
    }

    /// The run directory at `path`, which need not exist yet (nothing is read or locked).
    pub fn at(path: PathBuf) -> Self {
        Self {
            path,
            lock: Arc::default(),
        }
    }

    /// Take the directory's exclusive lock now (every writing method takes it anyway): call
    /// it right after [`open`](Self::open) to resume, so that a second process on a live
    /// run stops at once. Idempotent; the lock is released when the last clone of this
    /// `RunDir` (and of its [`MetricsWriter`]) is dropped.
    pub fn lock(&self) -> Result<Arc<RunLock>> {
        let mut held = self.lock.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(l) = held.as_ref() {
            return Ok(l.clone());
        }
        let l = Arc::new(RunLock::acquire(&self.path)?);
        *held = Some(l.clone());
        Ok(l)
    }

    pub fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    pub fn write_config(&self, cfg: &GailConfig) -> Result<()> {
        self.lock()?;
        write_atomic(&self.file(CONFIG), cfg.to_toml_string().as_bytes())
    }

    pub fn read_config(&self) -> Result<GailConfig> {
        let p = self.file(CONFIG);
        Ok(GailConfig::load(&p.to_string_lossy(), &[])?)
    }

    /// Save named tensors and `meta` atomically, with the [`config_hash`] of the
    /// directory's `config.toml` (when it has one).
    pub fn save_checkpoint(
        &self,
        tensors: Vec<(String, Tensor)>,
        meta: &CheckpointMeta,
    ) -> Result<()> {
        self.lock()?;
        let mut metadata = BTreeMap::from([(META_KEY.to_string(), serde_json::to_string(meta)?)]);
        if self.file(CONFIG).is_file() {
            metadata.insert(CONFIG_HASH_KEY.into(), config_hash(&self.read_config()?)?);
        }
        save_tensors(&self.file(CHECKPOINT), &tensors, &metadata)?;
        Ok(())
    }

    /// Whether a checkpoint exists.
    pub fn has_checkpoint(&self) -> bool {
        self.file(CHECKPOINT).is_file()
    }

    /// Refuse the file `p` whose recorded config hash `saved` is neither the [`config_hash`]
    /// of the directory's `config.toml` nor its legacy hash.
    fn check_belongs(&self, p: &Path, saved: &str) -> Result<()> {
        let cfg = self.read_config()?;
        let now = config_hash(&cfg)?;
        if saved != now && saved != hash::legacy_config_hash(&cfg)? {
            bail!(
                "{} belongs to another config ({saved}; {} hashes to {now}): {CONFIG} \
                 was changed in a key other than {}, or the file was copied \
                 from another run; undo the change, or start a new run",
                p.display(),
                self.file(CONFIG).display(),
                UNHASHED_KEYS.join(", ")
            );
        }
        Ok(())
    }

    /// Load the checkpoint's tensors and metadata, refusing a checkpoint whose recorded
    /// [`config_hash`] is not that of the directory's `config.toml`.
    pub fn load_checkpoint(&self) -> Result<(Checkpoint, CheckpointMeta)> {
        let p = self.file(CHECKPOINT);
        let ckpt = load_checkpoint(&p, &Device::Cpu)?;
        match ckpt.metadata.get(CONFIG_HASH_KEY) {
            Some(saved) => self.check_belongs(&p, saved)?,
            None => eprintln!(
                "warning: {} records no config hash (written by an earlier qgail); it cannot be checked against {CONFIG}",
                p.display()
            ),
        }
        let json = ckpt.metadata.get(META_KEY).with_context(|| {
            format!(
                "{} has no training metadata (written by an older qgail?)",
                p.display()
            )
        })?;
        let meta: CheckpointMeta = serde_json::from_str(json).context("checkpoint metadata")?;
        Ok((ckpt, meta))
    }

    pub fn write_summary(&self, s: &Summary) -> Result<()> {
        self.lock()?;
        write_atomic(
            &self.file(SUMMARY),
            serde_json::to_string_pretty(s)?.as_bytes(),
        )
    }

    pub fn read_summary(&self) -> Result<Summary> {
        let p = self.file(SUMMARY);
        let text =
            std::fs::read_to_string(&p).with_context(|| format!("cannot read {}", p.display()))?;
        Ok(serde_json::from_str(&text)?)
    }
}

/// Write `bytes` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    crate::nn::checkpoint::write_atomic(path, bytes)
        .with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checkpoint_round_trip_and_metrics_truncation() -> Result<()> {
        let tmp = tempfile::tempdir()?;
        let run = RunDir::create(tmp.path(), "CartPole-v1", "qgail", 3)?;
        let name = run.path.file_name().unwrap().to_string_lossy().to_string();
        assert!(name.starts_with("CartPole-v1__qgail__3__"), "{name}");
        run.write_config(&GailConfig::default())?;
        assert_eq!(
            RunDir::open(&run.path)?.read_config()?,
            GailConfig::default()
        );

        let t = Tensor::new(&[1.5f32, -2.0], &Device::Cpu)?;
        let meta = CheckpointMeta {
            iteration: 7,
            env_steps: 700,
            rng: (vec![7; 32], 2, 1u128 << 70),
            ..Default::default()
        };
        run.save_checkpoint(vec![("w".into(), t)], &meta)?;
        let (ckpt, back) = run.load_checkpoint()?;
        assert_eq!(back, meta);
        assert_eq!(ckpt.tensors["w"].to_vec1::<f32>()?, vec![1.5, -2.0]);
        let left: Vec<_> = std::fs::read_dir(&run.path)?
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains("tmp"))
            .collect();
        assert!(left.is_empty(), "{left:?}");

        let groups = vec!["var".to_string()];
        let mut w = MetricsWriter::open(&run, &groups, None)?;
        for i in 1..=5 {
            let row = MetricsRow {
                iteration: i,
                eval_return: f64::NAN,
                ..Default::default()
            };
            w.write(&row, &BTreeMap::from([("var".to_string(), i as f64)]))?;
        }
        drop(w);
        let mut w = MetricsWriter::open(&run, &groups, Some(3))?;
        w.write(
            &MetricsRow {
                iteration: 4,
                ..Default::default()
            },
            &BTreeMap::new(),
        )?;
        drop(w);
        let (names, rows) = read_metrics(&run)?;
        assert_eq!(names.last().unwrap(), "grad_norm_var");
        let its: Vec<f64> = rows.iter().map(|r| r[0]).collect();
        assert_eq!(its, vec![1.0, 2.0, 3.0, 4.0]);
        assert!(rows[0][3].is_nan());
        Ok(())
    }

    #[test]
    fn open_rejects_non_run_dir() {
        let tmp = tempfile::tempdir().unwrap();
        let e = RunDir::open(tmp.path()).unwrap_err().to_string();
        assert!(e.contains("is not a run directory"), "{e}");
    }
}
