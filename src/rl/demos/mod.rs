//! Expert demonstrations as `.npz` files readable with plain `numpy.load` (schema in
//! `docs/expert-npz.md`).
//!
//! Written compressed (deflate), atomically. Read from compressed or uncompressed
//! archives, accepting what `numpy.savez` produces from Gymnasium rollouts: float32 or
//! float64 observations, int64/int32/uint8 discrete actions, strings as `<U`/`|S` arrays.
//! A truncated or malformed file gives one error line naming the file and the problem.

use std::io::{Cursor, Read, Seek};
use std::path::{Path, PathBuf};

use ndarray::{ArrayD, IxDyn};
use ndarray_npy::{
    NpzReader, NpzWriter, ReadDataError, ReadableElement, WritableElement, WriteDataError,
};
use py_literal::Value as PyValue;
use thiserror::Error;

use super::episodes::Episode;
use crate::envs::Action;

/// A demonstration file could not be read or written.
#[derive(Debug, Error)]
#[error("{path}: {reason}")]
pub struct DemoError {
    pub path: PathBuf,
    pub reason: String,
}

/// Actions of all steps.
#[derive(Clone, Debug, PartialEq)]
pub enum DemoActions {
    Discrete(Vec<i64>),
    /// Row-major `[steps, dim]`.
    Continuous {
        dim: usize,
        data: Vec<f64>,
    },
}

/// Expert demonstrations: all episodes' steps concatenated, plus episode boundaries.
#[derive(Clone, Debug, PartialEq)]
pub struct Demonstrations {
    pub env_id: String,
    /// `ppo`, `dqn`, `a3c-ppo`, `grape` or whatever produced the file.
    pub algo: String,
    pub seed: Option<i64>,
    pub obs_dim: usize,
    /// Row-major `[steps, obs_dim]`.
    pub observations: Vec<f64>,
    pub actions: DemoActions,
    /// Per-step rewards (`[steps]`).
    pub rewards: Vec<f64>,
    /// Steps of each episode; they sum to the number of steps.
    pub episode_lengths: Vec<usize>,
    pub episode_returns: Vec<f64>,
    /// Optional per-step QFI (quantum sensor).
    pub qfi: Option<Vec<f64>>,
}

impl Demonstrations {
    /// Concatenate recorded episodes (they must have been run with `record = true`).
    pub fn from_episodes(
        env_id: &str,
        algo: &str,
        seed: Option<i64>,
        episodes: &[Episode],
    ) -> Self {
        let obs_dim = episodes
            .iter()
            .find_map(|e| e.observations.first())
            .map_or(0, Vec::len);
        let observations = episodes
            .iter()
            .flat_map(|e| e.observations.iter().flatten().copied())
            .collect();
        let all: Vec<&Action> = episodes.iter().flat_map(|e| &e.actions).collect();
        let actions = match all.first() {
            Some(Action::Continuous(v)) => DemoActions::Continuous {
                dim: v.len(),
                data: all
                    .iter()
                    .flat_map(|a| match a {
                        Action::Continuous(v) => v.clone(),
                        Action::Discrete(i) => vec![*i as f64],
                    })
                    .collect(),
            },
            _ => DemoActions::Discrete(
                all.iter()
                    .map(|a| match a {
                        Action::Discrete(i) => *i as i64,
                        Action::Continuous(v) => v[0] as i64,
                    })
                    .collect(),
            ),
        };
        let has_qfi = !episodes.is_empty() && episodes.iter().all(|e| e.qfi.len() == e.len());
        Self {
            env_id: env_id.to_string(),
            algo: algo.to_string(),
            seed,
            obs_dim,
            observations,
            actions,
            rewards: episodes
                .iter()
                .flat_map(|e| e.rewards.iter().copied())
                .collect(),
            episode_lengths: episodes.iter().map(Episode::len).collect(),
            episode_returns: episodes.iter().map(Episode::total_reward).collect(),
            qfi: has_qfi.then(|| {
                episodes
                    .iter()
                    .flat_map(|e| e.qfi.iter().copied())
                    .collect()
            }),
        }
    }

    pub fn num_steps(&self) -> usize {
        self.rewards.len()
    }

    pub fn num_episodes(&self) -> usize {
        self.episode_lengths.len()
    }

    pub fn mean_return(&self) -> f64 {
        self.episode_returns.iter().sum::<f64>() / self.num_episodes().max(1) as f64
    }

    /// Observation of step `k`.
    pub fn observation(&self, k: usize) -> &[f64] {
        &self.observations[k * self.obs_dim..(k + 1) * self.obs_dim]
    }

    /// Action of step `k`.
    pub fn action(&self, k: usize) -> Action {
        match &self.actions {
            DemoActions::Discrete(a) => Action::Discrete(a[k] as usize),
            DemoActions::Continuous { dim, data } => {
                Action::Continuous(data[k * dim..(k + 1) * dim].to_vec())
            }
        }
    }

    /// Consistency of shapes and values; the message names the array.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.num_steps();
        if self.obs_dim == 0 && n > 0 {
            return Err("`observations` has zero columns".into());
        }
        if self.observations.len() != n * self.obs_dim {
            return Err(format!(
                "`observations` has {} rows but `rewards` has {n}",
                self.observations.len() / self.obs_dim.max(1)
            ));
        }
        let n_act = match &self.actions {
            DemoActions::Discrete(a) => a.len(),
            DemoActions::Continuous { dim, data } => data.len() / dim.max(&1),
        };
        if n_act != n {
            return Err(format!("`actions` has {n_act} rows but `rewards` has {n}"));
        }
        if let DemoActions::Discrete(a) = &self.actions {
            if let Some(bad) = a.iter().find(|&&x| x < 0) {
                return Err(format!("`actions` contains the negative index {bad}"));
            }
        }
        let total: usize = self.episode_lengths.iter().sum();
        if total != n {
            return Err(format!(
                "`episode_lengths` sum to {total} but there are {n} steps"
            ));
        }
        if self.episode_returns.len() != self.episode_lengths.len() {
            return Err(format!(
                "`episode_returns` has {} entries but `episode_lengths` has {}",
                self.episode_returns.len(),
                self.episode_lengths.len()
            ));
        }
        if let Some(k) = self.observations.iter().position(|x| !x.is_finite()) {
            return Err(format!(
                "`observations` row {} is not finite",
                k / self.obs_dim
            ));
        }
        if let Some(q) = &self.qfi {
            if q.len() != n {
                return Err(format!(
                    "`qfi` has {} entries but there are {n} steps",
                    q.len()
                ));
            }
        }
        Ok(())
    }

    /// Write a compressed `.npz` atomically.
    pub fn save(&self, path: &Path) -> Result<(), DemoError> {
        let err = |reason: String| DemoError {
            path: path.to_path_buf(),
            reason,
        };
        self.validate().map_err(err)?;
        let bytes = self.to_npz_bytes().map_err(|e| err(e.to_string()))?;
        crate::nn::checkpoint::write_atomic(path, &bytes).map_err(|e| err(e.to_string()))
    }

    fn to_npz_bytes(&self) -> Result<Vec<u8>, Box<dyn std::error::Error>> {
        let n = self.num_steps();
        let mut w = NpzWriter::new_compressed(Cursor::new(Vec::new()));
        w.add_array(
            "observations",
            &ArrayD::from_shape_vec(IxDyn(&[n, self.obs_dim]), self.observations.clone())?,
        )?;
        match &self.actions {
            DemoActions::Discrete(a) => {
                w.add_array("actions", &ArrayD::from_shape_vec(IxDyn(&[n]), a.clone())?)?
            }
            DemoActions::Continuous { dim, data } => w.add_array(
                "actions",
                &ArrayD::from_shape_vec(IxDyn(&[n, *dim]), data.clone())?,
            )?,
        }
        w.add_array(
            "rewards",
            &ArrayD::from_shape_vec(IxDyn(&[n]), self.rewards.clone())?,
        )?;
        let lengths: Vec<i64> = self.episode_lengths.iter().map(|&l| l as i64).collect();
        w.add_array(
            "episode_lengths",
            &ArrayD::from_shape_vec(IxDyn(&[lengths.len()]), lengths)?,
        )?;
        w.add_array(
            "episode_returns",
            &ArrayD::from_shape_vec(
                IxDyn(&[self.episode_returns.len()]),
                self.episode_returns.clone(),
            )?,
        )?;
        if let Some(q) = &self.qfi {
            w.add_array("qfi", &ArrayD::from_shape_vec(IxDyn(&[n]), q.clone())?)?;
        }
        w.add_array("env_id", &ndarray::arr0(NpyStr(self.env_id.clone())))?;
        w.add_array("algo", &ndarray::arr0(NpyStr(self.algo.clone())))?;
        if let Some(s) = self.seed {
            w.add_array("seed", &ndarray::arr0(s))?;
        }
        Ok(w.finish()?.into_inner())
    }

    /// Read a compressed or uncompressed `.npz`.
    pub fn load(path: &Path) -> Result<Self, DemoError> {
        let err = |reason: String| DemoError {
            path: path.to_path_buf(),
            reason,
        };
        let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
        let mut npz = NpzReader::new(Cursor::new(bytes)).map_err(|e| {
            err(format!(
                "not a readable .npz archive (truncated or corrupt?): {e}"
            ))
        })?;
        let names = npz
            .names()
            .map_err(|e| err(format!("corrupt .npz archive: {e}")))?;
        let has = |n: &str| names.iter().any(|x| x == n || x == &format!("{n}.npy"));
        for required in [
            "observations",
            "actions",
            "rewards",
            "episode_lengths",
            "env_id",
        ] {
            if !has(required) {
                return Err(err(format!(
                    "missing array `{required}` (found: {})",
                    names.join(", ")
                )));
            }
        }
        let obs = read_float(&mut npz, "observations").map_err(err)?;
        if obs.ndim() != 2 {
            return Err(err(format!(
                "`observations` must be 2-D [steps, obs_dim], got shape {:?}",
                obs.shape()
            )));
        }
        let obs_dim = obs.shape()[1];
        let actions = match read_int(&mut npz, "actions") {
            Ok(a) if a.ndim() == 1 => DemoActions::Discrete(a.iter().copied().collect()),
            Ok(a) => {
                return Err(err(format!(
                    "integer `actions` must be 1-D, got shape {:?}",
                    a.shape()
                )))
            }
            Err(_) => {
                let a = read_float(&mut npz, "actions").map_err(err)?;
                match a.ndim() {
                    1 => DemoActions::Continuous {
                        dim: 1,
                        data: a.iter().copied().collect(),
                    },
                    2 => DemoActions::Continuous {
                        dim: a.shape()[1],
                        data: a.iter().copied().collect(),
                    },
                    _ => {
                        return Err(err(format!(
                            "`actions` must be 1-D or 2-D, got shape {:?}",
                            a.shape()
                        )))
                    }
                }
            }
        };
        let rewards: Vec<f64> = read_float(&mut npz, "rewards")
            .map_err(err)?
            .iter()
            .copied()
            .collect();
        let lengths = read_int(&mut npz, "episode_lengths").map_err(err)?;
        if let Some(bad) = lengths.iter().find(|&&l| l <= 0) {
            return Err(err(format!(
                "`episode_lengths` contains {bad}; every episode needs at least one step"
            )));
        }
        let episode_lengths: Vec<usize> = lengths.iter().map(|&l| l as usize).collect();
        let episode_returns = if has("episode_returns") {
            read_float(&mut npz, "episode_returns")
                .map_err(err)?
                .iter()
                .copied()
                .collect()
        } else {
            let mut start = 0;
            episode_lengths
                .iter()
                .map(|&l| {
                    let r = rewards
                        .get(start..start + l)
                        .map_or(f64::NAN, |s| s.iter().sum());
                    start += l;
                    r
                })
                .collect()
        };
        let qfi = if has("qfi") {
            Some(
                read_float(&mut npz, "qfi")
                    .map_err(err)?
                    .iter()
                    .copied()
                    .collect(),
            )
        } else {
            None
        };
        let env_id = read_str(&mut npz, "env_id").map_err(err)?;
        let algo = if has("algo") {
            read_str(&mut npz, "algo").map_err(err)?
        } else {
            "unknown".into()
        };
        let seed = if has("seed") {
            read_int(&mut npz, "seed")
                .map_err(err)?
                .iter()
                .next()
                .copied()
        } else {
            None
        };
        let demos = Self {
            env_id,
            algo,
            seed,
            obs_dim,
            observations: obs.iter().copied().collect(),
            actions,
            rewards,
            episode_lengths,
            episode_returns,
            qfi,
        };
        demos.validate().map_err(err)?;
        Ok(demos)
    }
}

fn read_float<R: Read + Seek>(npz: &mut NpzReader<R>, name: &str) -> Result<ArrayD<f64>, String> {
    if let Ok(a) = npz.by_name::<ndarray::OwnedRepr<f64>, IxDyn>(name) {
        return Ok(a);
    }
    npz.by_name::<ndarray::OwnedRepr<f32>, IxDyn>(name)
        .map(|a| a.mapv(f64::from))
        .map_err(|e| format!("array `{name}` must be float32 or float64 ({e})"))
}

fn read_int<R: Read + Seek>(npz: &mut NpzReader<R>, name: &str) -> Result<ArrayD<i64>, String> {
    if let Ok(a) = npz.by_name::<ndarray::OwnedRepr<i64>, IxDyn>(name) {
        return Ok(a);
    }
    if let Ok(a) = npz.by_name::<ndarray::OwnedRepr<i32>, IxDyn>(name) {
        return Ok(a.mapv(i64::from));
    }
    if let Ok(a) = npz.by_name::<ndarray::OwnedRepr<u8>, IxDyn>(name) {
        return Ok(a.mapv(i64::from));
    }
    npz.by_name::<ndarray::OwnedRepr<u32>, IxDyn>(name)
        .map(|a| a.mapv(i64::from))
        .map_err(|e| format!("array `{name}` must be an integer array ({e})"))
}

fn read_str<R: Read + Seek>(npz: &mut NpzReader<R>, name: &str) -> Result<String, String> {
    let a = npz
        .by_name::<ndarray::OwnedRepr<NpyStr>, IxDyn>(name)
        .map_err(|e| format!("array `{name}` must be a string ({e})"))?;
    a.iter()
        .next()
        .map(|s| s.0.clone())
        .ok_or_else(|| format!("array `{name}` is empty"))
}

/// A numpy string element: written as `<U64` (UTF-32), read from `<U{n}` or `|S{n}`.
#[derive(Clone, Debug, PartialEq)]
struct NpyStr(String);

const NPY_STR_LEN: usize = 64;

impl WritableElement for NpyStr {
    fn type_descriptor() -> PyValue {
        PyValue::String(format!("<U{NPY_STR_LEN}"))
    }
    fn write<W: std::io::Write>(&self, mut writer: W) -> Result<(), WriteDataError> {
        let chars: Vec<char> = self.0.chars().collect();
        if chars.len() > NPY_STR_LEN {
            return Err(WriteDataError::FormatData(
                format!(
                    "string `{}` is longer than {NPY_STR_LEN} characters",
                    self.0
                )
                .into(),
            ));
        }
        for k in 0..NPY_STR_LEN {
            let c = chars.get(k).map_or(0u32, |&c| c as u32);
            writer.write_all(&c.to_le_bytes())?;
        }
        Ok(())
    }
    fn write_slice<W: std::io::Write>(slice: &[Self], mut writer: W) -> Result<(), WriteDataError> {
        slice.iter().try_for_each(|s| s.write(&mut writer))
    }
}

impl ReadableElement for NpyStr {
    fn read_to_end_exact_vec<R: Read>(
        mut reader: R,
        type_desc: &PyValue,
        len: usize,
    ) -> Result<Vec<Self>, ReadDataError> {
        let PyValue::String(desc) = type_desc else {
            return Err(ReadDataError::WrongDescriptor(type_desc.clone()));
        };
        let (utf32, width) = if let Some(w) = desc.strip_prefix("<U") {
            (true, w)
        } else if let Some(w) = desc.strip_prefix("|S") {
            (false, w)
        } else {
            return Err(ReadDataError::WrongDescriptor(type_desc.clone()));
        };
        let width: usize = width
            .parse()
            .map_err(|_| ReadDataError::WrongDescriptor(type_desc.clone()))?;
        let unit = if utf32 { 4 } else { 1 };
        let mut bytes = vec![0u8; len * width * unit];
        reader
            .read_exact(&mut bytes)
            .map_err(|_| ReadDataError::MissingData)?;
        let mut rest = Vec::new();
        reader.read_to_end(&mut rest)?;
        if !rest.is_empty() {
            return Err(ReadDataError::ExtraBytes(rest.len()));
        }
        let out = bytes
            .chunks(width * unit)
            .map(|item| {
                let s: String = if utf32 {
                    item.chunks_exact(4)
                        .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
                        .take_while(|&c| c != 0)
                        .map(|c| char::from_u32(c).unwrap_or('\u{FFFD}'))
                        .collect()
                } else {
                    String::from_utf8_lossy(item)
                        .trim_end_matches('\0')
                        .to_string()
                };
                NpyStr(s)
            })
            .collect();
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Demonstrations {
        let ep = |n: usize, r: f64| Episode {
            observations: (0..n).map(|t| vec![t as f64, -0.5 * t as f64]).collect(),
            actions: (0..n).map(|t| Action::Discrete(t % 2)).collect(),
            rewards: vec![r; n],
            terminated: true,
            qfi: vec![],
        };
        Demonstrations::from_episodes("CartPole-v1", "ppo", Some(7), &[ep(3, 1.0), ep(2, 0.5)])
    }

    #[test]
    fn round_trip_compressed() -> anyhow::Result<()> {
        let dir = tempfile::tempdir()?;
        let path = dir.path().join("d.npz");
        let d = sample();
        assert_eq!(d.episode_returns, vec![3.0, 1.0]);
        d.save(&path)?;
        assert_eq!(Demonstrations::load(&path)?, d);
        Ok(())
    }

    #[test]
    fn reads_uncompressed_float32_int32_and_bytes_strings() -> anyhow::Result<()> {
        // What `np.savez(f, observations=obs.astype(np.float32), actions=a.astype(np.int32),
        // rewards=r, episode_lengths=l, env_id=np.bytes_(b"CartPole-v1"))` writes.
        let dir = tempfile::tempdir()?;
        let path = dir.path().join("u.npz");
        let mut w = NpzWriter::new(std::fs::File::create(&path)?);
        w.add_array("observations", &ndarray::arr2(&[[0.5f32, 1.0], [1.5, 2.0]]))?;
        w.add_array("actions", &ndarray::arr1(&[1i32, 0]))?;
        w.add_array("rewards", &ndarray::arr1(&[1.0f64, 1.0]))?;
        w.add_array("episode_lengths", &ndarray::arr1(&[2i64]))?;
        w.add_array("env_id", &ndarray::arr0(NpyStr("CartPole-v1".into())))?;
        w.finish()?;
        let d = Demonstrations::load(&path)?;
        assert_eq!(d.env_id, "CartPole-v1");
        assert_eq!(d.algo, "unknown");
        assert_eq!(d.actions, DemoActions::Discrete(vec![1, 0]));
        assert_eq!(d.episode_returns, vec![2.0]);
        assert_eq!(d.observation(1), &[1.5, 2.0]);
        Ok(())
    }
}
