//! Named tensors to and from safetensors files, with string metadata.
//!
//! Saving is atomic: the bytes go to a temporary file in the destination directory, which
//! is flushed to disk and then renamed over the destination, so a run killed mid-write
//! leaves the previous checkpoint intact. Files are plain safetensors (readable with
//! `safetensors.numpy.load_file` or `safetensors.torch.load_file`); f32 and f64 tensors
//! are supported.
//!
//! Integrity: every file carries, under the metadata key [`CHECKSUM_KEY`], a checksum of its
//! tensors and of its other metadata entries ([`digest`]); loading recomputes it and refuses
//! a file whose contents no longer match ("was modified or is corrupt"), and refuses a tensor
//! holding NaN or ±inf (written by a run that diverged). Files without the key (written by
//! an earlier qgail, or by another tool) still load, with a one-line warning on stderr that
//! their integrity cannot be checked: refusing them would strand every existing run and
//! expert, and saving again adds the checksum.

mod atomic;
pub mod digest;

pub use atomic::write_atomic;

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use candle_core::{DType, Device, Tensor, Var};
use safetensors::{Dtype, SafeTensors};
use thiserror::Error;

/// Checkpoint errors; each names the file and what is wrong.
#[derive(Debug, Error)]
pub enum CheckpointError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: not a valid safetensors file ({reason})")]
    Format { path: PathBuf, reason: String },
    #[error("{path}: tensor `{name}` has dtype {dtype}; only F32 and F64 are supported")]
    Dtype {
        path: PathBuf,
        name: String,
        dtype: String,
    },
    #[error("{path}: was modified or is corrupt (its checksum {stored} does not match its contents, {found}); use an intact copy or train again")]
    Corrupt {
        path: PathBuf,
        stored: String,
        found: String,
    },
    #[error("{path}: tensor `{name}` holds {value} at index {index} (the run that wrote it diverged); use an earlier checkpoint")]
    NonFinite {
        path: PathBuf,
        name: String,
        index: usize,
        value: f64,
    },
    #[error("checkpoint is missing tensor `{0}` (it has: {1})")]
    Missing(String, String),
    #[error("checkpoint tensor `{name}` has shape {found:?}, the model expects {expected:?}")]
    Shape {
        name: String,
        found: Vec<usize>,
        expected: Vec<usize>,
    },
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
}

/// Metadata key of the checksum ([`digest::checksum`]) written by [`save_tensors`].
pub const CHECKSUM_KEY: &str = "qgail.checksum";

/// Tensors by name plus string metadata (e.g. the network config as JSON).
#[derive(Debug, Default)]
pub struct Checkpoint {
    pub tensors: BTreeMap<String, Tensor>,
    pub metadata: BTreeMap<String, String>,
}

impl Checkpoint {
    /// Copy the saved values into `vars` (matched by name); every var must be present
    /// with the same shape (checked for all before any is written). Values are converted
    /// to each var's dtype.
    pub fn restore(&self, vars: &[(String, Var)]) -> Result<(), CheckpointError> {
        let mut matched = Vec::with_capacity(vars.len());
        for (name, var) in vars {
            let t = self.tensors.get(name).ok_or_else(|| {
                let have = self.tensors.keys().cloned().collect::<Vec<_>>().join(", ");
                CheckpointError::Missing(name.clone(), have)
            })?;
            if t.dims() != var.dims() {
                return Err(CheckpointError::Shape {
                    name: name.clone(),
                    found: t.dims().to_vec(),
                    expected: var.dims().to_vec(),
                });
            }
            matched.push((t, var));
        }
        for (t, var) in matched {
            var.set(&t.to_dtype(var.dtype())?.to_device(var.device())?)?;
        }
        Ok(())
    }

    /// The tensor saved under `name`, if any.
    pub fn get(&self, name: &str) -> Option<&Tensor> {
        self.tensors.get(name)
    }

    /// A metadata entry, or a clear error naming the key.
    pub fn meta(&self, key: &str) -> Result<&str, CheckpointError> {
        self.metadata
            .get(key)
            .map(String::as_str)
            .ok_or_else(|| CheckpointError::Format {
                path: PathBuf::from("checkpoint"),
                reason: format!("metadata key `{key}` is missing"),
            })
    }
}

/// Load a checkpoint written for `algo` (metadata key `algo`) around one MLP whose
/// [`MlpConfig`](crate::nn::MlpConfig) is stored as JSON under the metadata key `mlp`.
/// `what` names the expected network in errors (e.g. "a DQN Q network").
pub fn load_mlp_checkpoint(
    path: &Path,
    algo: &str,
    what: &str,
    device: &Device,
) -> Result<(Checkpoint, crate::nn::MlpConfig), CheckpointError> {
    let ckpt = load_checkpoint(path, device)?;
    let format = |reason: String| CheckpointError::Format {
        path: path.to_path_buf(),
        reason,
    };
    match ckpt.metadata.get("algo").map(String::as_str) {
        Some(found) if found == algo => {}
        Some(other) => return Err(format(format!("checkpoint is for `{other}`, not {what}"))),
        None => {
            return Err(format(format!(
                "metadata key `algo` is missing (not a qgail {algo} checkpoint)"
            )))
        }
    }
    let mlp = ckpt
        .metadata
        .get("mlp")
        .ok_or_else(|| format("metadata key `mlp` is missing".into()))?;
    let cfg = serde_json::from_str(mlp)
        .map_err(|e| format(format!("metadata `mlp` is not a network config: {e}")))?;
    Ok((ckpt, cfg))
}

/// Save `vars` (name → variable) and `metadata` to `path` atomically.
pub fn save_checkpoint(
    path: &Path,
    vars: &[(String, Var)],
    metadata: &BTreeMap<String, String>,
) -> Result<(), CheckpointError> {
    let tensors: Vec<(String, Tensor)> = vars
        .iter()
        .map(|(n, v)| (n.clone(), v.as_tensor().clone()))
        .collect();
    save_tensors(path, &tensors, metadata)
}

/// Save named tensors (f64 stays f64, every other dtype is written as f32) and `metadata`
/// to `path` atomically.
pub fn save_tensors(
    path: &Path,
    tensors: &[(String, Tensor)],
    metadata: &BTreeMap<String, String>,
) -> Result<(), CheckpointError> {
    let io = |source| CheckpointError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut owned: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = Vec::with_capacity(tensors.len());
    for (name, tensor) in tensors {
        let t = tensor.flatten_all()?;
        let (dtype, bytes) = match t.dtype() {
            DType::F64 => (
                Dtype::F64,
                t.to_vec1::<f64>()?
                    .iter()
                    .flat_map(|x| x.to_le_bytes())
                    .collect(),
            ),
            _ => (
                Dtype::F32,
                t.to_dtype(DType::F32)?
                    .to_vec1::<f32>()?
                    .iter()
                    .flat_map(|x| x.to_le_bytes())
                    .collect(),
            ),
        };
        owned.push((name.clone(), dtype, tensor.dims().to_vec(), bytes));
    }
    let views = owned
        .iter()
        .map(|(n, d, s, b)| {
            safetensors::tensor::TensorView::new(*d, s.clone(), b).map(|v| (n.clone(), v))
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| CheckpointError::Format {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
    let sum = digest::checksum(
        owned
            .iter()
            .map(|(n, d, s, b)| (n.as_str(), dtype_name(*d), &s[..], &b[..])),
        metadata,
        CHECKSUM_KEY,
    );
    let mut meta: HashMap<String, String> = metadata.clone().into_iter().collect();
    meta.insert(CHECKSUM_KEY.to_string(), sum);
    let bytes = safetensors::serialize(views, Some(meta)).map_err(|e| CheckpointError::Format {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    write_atomic(path, &bytes).map_err(io)
}

fn dtype_name(d: Dtype) -> &'static str {
    match d {
        Dtype::F32 => "F32",
        Dtype::F64 => "F64",
        _ => "other",
    }
}

/// Load every tensor and the metadata of a safetensors file onto `device`, checking its
/// checksum and that every value is finite (see the module doc).
pub fn load_checkpoint(path: &Path, device: &Device) -> Result<Checkpoint, CheckpointError> {
    let io = |source| CheckpointError::Io {
        path: path.to_path_buf(),
        source,
    };
    let bytes = crate::limits::read_file(path).map_err(io)?;
    let ckpt = load_checkpoint_bytes(&bytes, path, device)?;
    if !ckpt.metadata.contains_key(CHECKSUM_KEY) {
        eprintln!(
            "warning: {} has no checksum (written by an earlier qgail or another tool); its integrity cannot be checked",
            path.display()
        );
    }
    Ok(ckpt)
}

/// [`load_checkpoint`] of the bytes of a file; `path` is only used in messages. The
/// checksum is checked when present (the caller decides what its absence means).
pub fn load_checkpoint_bytes(
    bytes: &[u8],
    path: &Path,
    device: &Device,
) -> Result<Checkpoint, CheckpointError> {
    let format = |reason: String| CheckpointError::Format {
        path: path.to_path_buf(),
        reason,
    };
    let (_, header) = SafeTensors::read_metadata(bytes).map_err(|e| format(e.to_string()))?;
    let st = SafeTensors::deserialize(bytes).map_err(|e| format(e.to_string()))?;
    let metadata: BTreeMap<String, String> = header
        .metadata()
        .clone()
        .unwrap_or_default()
        .into_iter()
        .collect();
    let views = st.tensors();
    if let Some(stored) = metadata.get(CHECKSUM_KEY) {
        let found = digest::checksum(
            views
                .iter()
                .map(|(n, v)| (n.as_str(), dtype_name(v.dtype()), v.shape(), v.data())),
            &metadata,
            CHECKSUM_KEY,
        );
        if &found != stored {
            return Err(CheckpointError::Corrupt {
                path: path.to_path_buf(),
                stored: stored.clone(),
                found,
            });
        }
    }
    let mut tensors = BTreeMap::new();
    for (name, view) in views {
        let shape = view.shape().to_vec();
        let data = view.data();
        let (t, bad) = match view.dtype() {
            Dtype::F32 => {
                let v: Vec<f32> = data
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
                    .collect();
                let bad = v
                    .iter()
                    .position(|x| !x.is_finite())
                    .map(|i| (i, v[i] as f64));
                (Tensor::from_vec(v, shape, device)?, bad)
            }
            Dtype::F64 => {
                let v: Vec<f64> = data
                    .chunks_exact(8)
                    .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
                    .collect();
                let bad = v.iter().position(|x| !x.is_finite()).map(|i| (i, v[i]));
                (Tensor::from_vec(v, shape, device)?, bad)
            }
            other => {
                return Err(CheckpointError::Dtype {
                    path: path.to_path_buf(),
                    name,
                    dtype: format!("{other:?}"),
                })
            }
        };
        if let Some((index, value)) = bad {
            return Err(CheckpointError::NonFinite {
                path: path.to_path_buf(),
                name,
                index,
                value,
            });
        }
        tensors.insert(name, t);
    }
    Ok(Checkpoint { tensors, metadata })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::{Mlp, MlpConfig};
    use crate::rng::rng;

    #[test]
    fn round_trip_restores_values_and_metadata() -> anyhow::Result<()> {
        let dir = tempfile::tempdir()?;
        let path = dir.path().join("sub/ck.safetensors");
        let dev = Device::Cpu;
        let a = Mlp::new(MlpConfig::new(3, &[5], 2), &mut rng(1), &dev)?;
        let b = Mlp::new(MlpConfig::new(3, &[5], 2), &mut rng(2), &dev)?;
        let f64_var = Var::new(&[1.5f64, -2.5], &dev)?;
        let mut vars = a.named_vars("actor.");
        vars.push(("log_std".into(), f64_var.clone()));
        let meta = BTreeMap::from([("algo".to_string(), "ppo".to_string())]);
        save_checkpoint(&path, &vars, &meta)?;
        let ck = load_checkpoint(&path, &dev)?;
        assert_eq!(ck.meta("algo")?, "ppo");
        ck.restore(&b.named_vars("actor."))?;
        let x = Tensor::new(&[[0.1f32, 0.2, 0.3]], &dev)?;
        assert_eq!(
            a.forward(&x)?.to_vec2::<f32>()?,
            b.forward(&x)?.to_vec2::<f32>()?
        );
        assert_eq!(ck.tensors["log_std"].to_vec1::<f64>()?, vec![1.5, -2.5]);
        // No temporary file is left behind.
        let left: Vec<_> = std::fs::read_dir(dir.path().join("sub"))?.collect();
        assert_eq!(left.len(), 1);
        Ok(())
    }

    #[test]
    fn mismatches_and_garbage_give_clear_errors() -> anyhow::Result<()> {
        let dir = tempfile::tempdir()?;
        let dev = Device::Cpu;
        let path = dir.path().join("ck.safetensors");
        let a = Mlp::new(MlpConfig::new(3, &[5], 2), &mut rng(1), &dev)?;
        save_checkpoint(&path, &a.named_vars(""), &BTreeMap::new())?;
        let ck = load_checkpoint(&path, &dev)?;
        let wide = Mlp::new(MlpConfig::new(3, &[6], 2), &mut rng(1), &dev)?;
        let err = ck.restore(&wide.named_vars("")).unwrap_err().to_string();
        assert!(err.contains("layer0.") && err.contains("shape"), "{err}");
        let err = ck.restore(&a.named_vars("x.")).unwrap_err().to_string();
        assert!(err.contains("missing tensor `x.layer0.bias`"), "{err}");
        let junk = dir.path().join("junk.safetensors");
        std::fs::write(&junk, b"not a checkpoint")?;
        let err = load_checkpoint(&junk, &dev).unwrap_err().to_string();
        assert!(
            err.contains("junk.safetensors") && err.contains("not a valid safetensors"),
            "{err}"
        );
        let err = load_checkpoint(&dir.path().join("nope"), &dev)
            .unwrap_err()
            .to_string();
        assert!(err.contains("nope"), "{err}");
        Ok(())
    }
}
