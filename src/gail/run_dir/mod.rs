//! Run directories: `runs/<env>__<algo>__<seed>__<unix-time>/` with
//!
//! - `config.toml`: the resolved configuration (preset + `--set` + `--seed`);
//! - `metrics.csv`: one row per iteration ([`MetricsRow`], plus one `grad_norm_<group>`
//!   column per parameter group);
//! - `checkpoint.safetensors`: weights, optimizer moments and step counts, and a JSON
//!   metadata entry `gail` (iteration, env steps, RNG position), written by
//!   [`crate::nn::checkpoint`] to a temporary file and renamed, so a killed run always
//!   leaves the last complete checkpoint;
//! - `summary.json` ([`Summary`]) and `learning_curve.png` at the end.
//!
//! `train --resume DIR` reopens the directory, truncates `metrics.csv` to the
//! checkpoint's iteration (rows written after the last checkpoint are replayed) and goes on.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use candle_core::{Device, Tensor};
use serde::{Deserialize, Serialize};

use super::bc::BcStats;
use super::config::GailConfig;
use crate::nn::checkpoint::{load_checkpoint, save_tensors, Checkpoint};

/// File names inside a run directory.
pub const CONFIG: &str = "config.toml";
pub const METRICS: &str = "metrics.csv";
pub const CHECKPOINT: &str = "checkpoint.safetensors";
pub const SUMMARY: &str = "summary.json";
pub const CURVE: &str = "learning_curve.png";
/// Safetensors metadata key of the [`CheckpointMeta`] JSON.
const META_KEY: &str = "gail";

/// One iteration's metrics (fixed columns of `metrics.csv`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MetricsRow {
    pub iteration: usize,
    /// Environment steps so far (all copies).
    pub env_steps: u64,
    /// Wall seconds since the start of training (resumed runs continue the clock).
    pub wall_s: f64,
    /// Mean true return of the periodic evaluation (NaN when not evaluated this iteration).
    /// Never used for training.
    pub eval_return: f64,
    /// Mean true return of the training episodes that finished this iteration (NaN if none).
    pub train_return: f64,
    /// Mean final QFI of the finished training episodes (sensor only; NaN otherwise).
    pub qfi: f64,
    /// Discriminator BCE loss.
    pub disc_loss: f64,
    /// Mean D on expert pairs.
    pub d_expert: f64,
    /// Mean D on policy pairs.
    pub d_policy: f64,
    /// Mean expert reward e_t over the batch.
    pub expert_reward: f64,
    pub policy_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    pub approx_kl: f64,
    pub clip_fraction: f64,
    /// Seconds spent this iteration sampling (line 2), on D (line 3 and the relabelling),
    /// on the PPO/value update (lines 4–5) and on evaluation: where the time goes.
    pub collect_s: f64,
    pub disc_s: f64,
    pub update_s: f64,
    pub eval_s: f64,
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
}

/// A run directory on disk.
#[derive(Clone, Debug)]
pub struct RunDir {
    pub path: PathBuf,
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
        let base = format!("{env}__{algo}__{seed}__{now}");
        for k in 0..1000 {
            let name = if k == 0 {
                base.clone()
            } else {
                format!("{base}_{k}")
            };
            let path = parent.join(name);
            match std::fs::create_dir(&path) {
                Ok(()) => return Ok(Self { path }),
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

    /// Open an existing run directory (for `--resume` and `eval`).
    pub fn open(path: &Path) -> Result<Self> {
        if !path.join(CONFIG).is_file() {
            bail!("{} is not a run directory (no {CONFIG})", path.display());
        }
        Ok(Self {
            path: path.to_path_buf(),
        })
    }

    pub fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    pub fn write_config(&self, cfg: &GailConfig) -> Result<()> {
        write_atomic(&self.file(CONFIG), cfg.to_toml_string().as_bytes())
    }

    pub fn read_config(&self) -> Result<GailConfig> {
        let p = self.file(CONFIG);
        Ok(GailConfig::load(&p.to_string_lossy(), &[])?)
    }

    /// Save named tensors and `meta` atomically.
    pub fn save_checkpoint(
        &self,
        tensors: Vec<(String, Tensor)>,
        meta: &CheckpointMeta,
    ) -> Result<()> {
        let metadata = BTreeMap::from([(META_KEY.to_string(), serde_json::to_string(meta)?)]);
        save_tensors(&self.file(CHECKPOINT), &tensors, &metadata)?;
        Ok(())
    }

    /// Whether a checkpoint exists.
    pub fn has_checkpoint(&self) -> bool {
        self.file(CHECKPOINT).is_file()
    }

    /// Load the checkpoint's tensors and metadata.
    pub fn load_checkpoint(&self) -> Result<(Checkpoint, CheckpointMeta)> {
        let p = self.file(CHECKPOINT);
        let ckpt = load_checkpoint(&p, &Device::Cpu)
            .with_context(|| format!("cannot read checkpoint {}", p.display()))?;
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

/// Appends rows to `metrics.csv`: the [`MetricsRow`] columns then `grad_norm_<group>`.
pub struct MetricsWriter {
    writer: csv::Writer<std::fs::File>,
    groups: Vec<String>,
}

fn header(groups: &[String]) -> Vec<String> {
    let mut h: Vec<String> = [
        "iteration",
        "env_steps",
        "wall_s",
        "eval_return",
        "train_return",
        "qfi",
        "disc_loss",
        "d_expert",
        "d_policy",
        "expert_reward",
        "policy_loss",
        "value_loss",
        "entropy",
        "approx_kl",
        "clip_fraction",
        "collect_s",
        "disc_s",
        "update_s",
        "eval_s",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    h.extend(groups.iter().map(|g| format!("grad_norm_{g}")));
    h
}

fn fields(r: &MetricsRow) -> Vec<String> {
    let f = |x: f64| {
        if x.is_nan() {
            String::new()
        } else {
            format!("{x:.6}")
        }
    };
    vec![
        r.iteration.to_string(),
        r.env_steps.to_string(),
        format!("{:.3}", r.wall_s),
        f(r.eval_return),
        f(r.train_return),
        f(r.qfi),
        f(r.disc_loss),
        f(r.d_expert),
        f(r.d_policy),
        f(r.expert_reward),
        f(r.policy_loss),
        f(r.value_loss),
        f(r.entropy),
        f(r.approx_kl),
        f(r.clip_fraction),
        format!("{:.4}", r.collect_s),
        format!("{:.4}", r.disc_s),
        format!("{:.4}", r.update_s),
        format!("{:.4}", r.eval_s),
    ]
}

impl MetricsWriter {
    /// Start `metrics.csv`, or — when `resume_from` is `Some(iteration)` — keep the rows with
    /// `iteration <= resume_from` and append after them.
    pub fn open(run: &RunDir, groups: &[String], resume_from: Option<usize>) -> Result<Self> {
        let path = run.file(METRICS);
        let mut kept: Vec<csv::StringRecord> = Vec::new();
        if let (Some(last), true) = (resume_from, path.is_file()) {
            let mut rdr = csv::ReaderBuilder::new().flexible(true).from_path(&path)?;
            for rec in rdr.records() {
                let rec = rec?;
                let it: usize = rec.get(0).unwrap_or("").parse().unwrap_or(usize::MAX);
                if it <= last {
                    kept.push(rec);
                }
            }
        }
        let tmp = path.with_extension("tmp");
        {
            let mut w = csv::Writer::from_path(&tmp)?;
            w.write_record(header(groups))?;
            for rec in &kept {
                w.write_record(rec)?;
            }
            w.flush()?;
        }
        std::fs::rename(&tmp, &path)?;
        let file = std::fs::OpenOptions::new().append(true).open(&path)?;
        let writer = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(file);
        Ok(Self {
            writer,
            groups: groups.to_vec(),
        })
    }

    /// Append one row; `grad_norms` maps group name → norm (missing → empty cell).
    pub fn write(&mut self, row: &MetricsRow, grad_norms: &BTreeMap<String, f64>) -> Result<()> {
        let mut rec = fields(row);
        for g in &self.groups {
            rec.push(
                grad_norms
                    .get(g)
                    .map(|x| format!("{x:.6}"))
                    .unwrap_or_default(),
            );
        }
        self.writer.write_record(&rec)?;
        self.writer.flush()?;
        Ok(())
    }
}

/// Read `metrics.csv` back as (column names, rows of f64; empty cells are NaN).
pub fn read_metrics(run: &RunDir) -> Result<(Vec<String>, Vec<Vec<f64>>)> {
    let mut rdr = csv::ReaderBuilder::new()
        .flexible(true)
        .from_path(run.file(METRICS))?;
    let names = rdr.headers()?.iter().map(|s| s.to_string()).collect();
    let mut rows = Vec::new();
    for rec in rdr.records() {
        rows.push(rec?.iter().map(|c| c.parse().unwrap_or(f64::NAN)).collect());
    }
    Ok((names, rows))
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
