//! Named tensors to and from safetensors files, with string metadata.
//!
//! Saving is atomic: the bytes go to a temporary file in the destination directory, which
//! is flushed to disk and then renamed over the destination, so a run killed mid-write
//! leaves the previous checkpoint intact. Files are plain safetensors (readable with
//! `safetensors.numpy.load_file` or `safetensors.torch.load_file`); f32 and f64 tensors
//! are supported.

use std::collections::{BTreeMap, HashMap};
use std::io::Write;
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
    let meta: HashMap<String, String> = metadata.clone().into_iter().collect();
    let bytes = safetensors::serialize(views, Some(meta)).map_err(|e| CheckpointError::Format {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    write_atomic(path, &bytes).map_err(io)
}

/// Write `bytes` to `path` via a temporary sibling file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir)?;
    let file_name = path
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{file_name}.tmp.{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Load every tensor and the metadata of a safetensors file onto `device`.
pub fn load_checkpoint(path: &Path, device: &Device) -> Result<Checkpoint, CheckpointError> {
    let bytes = std::fs::read(path).map_err(|source| CheckpointError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let format = |reason: String| CheckpointError::Format {
        path: path.to_path_buf(),
        reason,
    };
    let (_, header) = SafeTensors::read_metadata(&bytes).map_err(|e| format(e.to_string()))?;
    let st = SafeTensors::deserialize(&bytes).map_err(|e| format(e.to_string()))?;
    let mut tensors = BTreeMap::new();
    for (name, view) in st.tensors() {
        let shape = view.shape().to_vec();
        let data = view.data();
        let t = match view.dtype() {
            Dtype::F32 => {
                let v: Vec<f32> = data
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                    .collect();
                Tensor::from_vec(v, shape, device)?
            }
            Dtype::F64 => {
                let v: Vec<f64> = data
                    .chunks_exact(8)
                    .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
                    .collect();
                Tensor::from_vec(v, shape, device)?
            }
            other => {
                return Err(CheckpointError::Dtype {
                    path: path.to_path_buf(),
                    name,
                    dtype: format!("{other:?}"),
                })
            }
        };
        tensors.insert(name, t);
    }
    let metadata = header
        .metadata()
        .clone()
        .unwrap_or_default()
        .into_iter()
        .collect();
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
