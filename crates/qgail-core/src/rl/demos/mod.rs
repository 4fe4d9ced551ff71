//! Expert demonstrations as `.npz` files readable with plain `numpy.load` (schema in
//! `docs/expert-npz.md`).
//!
//! Written compressed (deflate), atomically. Read from compressed or uncompressed
//! archives, accepting what `numpy.savez` produces from Gymnasium rollouts: float32 or
//! float64 observations, int64/int32/uint8 discrete actions, strings as `<U`/`|S` arrays.
//! A truncated, corrupt or malformed file gives one error line naming the file, the array
//! and the problem; sizes declared by the file are checked before allocating
//! ([`crate::limits`]); every value is checked to be finite (and, for the network inputs,
//! within float32's range) by [`Demonstrations::validate`], and against an environment's
//! spaces by [`Demonstrations::validate_for`].

mod archive;
mod check;
mod npy;
mod npy_header;

use std::io::Cursor;
use std::path::{Path, PathBuf};

use ndarray::{ArrayD, IxDyn};
use ndarray_npy::NpzWriter;
use thiserror::Error;

use self::archive::Archive;
use self::npy::NpyStr;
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
    /// Per episode: it ended in a terminal state of the MDP (`None`: the file does not say,
    /// and an episode shorter than the task's time limit counts as terminated).
    pub terminated: Option<Vec<bool>>,
    /// Per episode: it was cut by a time limit (`None`: the file does not say). An episode
    /// with neither flag was cut by the recorder.
    pub truncated: Option<Vec<bool>>,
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
            // A recorded episode runs until the environment ends it.
            terminated: Some(episodes.iter().map(|e| e.terminated).collect()),
            truncated: Some(episodes.iter().map(|e| !e.terminated).collect()),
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
        for (name, flags) in [
            ("terminated", &self.terminated),
            ("truncated", &self.truncated),
        ] {
            if let Some(f) = flags {
                w.add_array(name, &ArrayD::from_shape_vec(IxDyn(&[f.len()]), f.clone())?)?;
            }
        }
        w.add_array("env_id", &ndarray::arr0(NpyStr(self.env_id.clone())))?;
        w.add_array("algo", &ndarray::arr0(NpyStr(self.algo.clone())))?;
        if let Some(s) = self.seed {
            w.add_array("seed", &ndarray::arr0(s))?;
        }
        Ok(w.finish()?.into_inner())
    }

    /// Read a compressed or uncompressed `.npz` (its size first checked against the
    /// memory budget, [`crate::limits`]).
    pub fn load(path: &Path) -> Result<Self, DemoError> {
        let err = |reason: String| DemoError {
            path: path.to_path_buf(),
            reason,
        };
        let bytes = crate::limits::read_file(path).map_err(|e| err(e.to_string()))?;
        Self::from_npz_bytes(&bytes).map_err(err)
    }

    /// Parse and [`validate`](Self::validate) the bytes of an `.npz`; the error names the
    /// array and the problem.
    pub fn from_npz_bytes(bytes: &[u8]) -> Result<Self, String> {
        let mut npz = Archive::open(bytes)?;
        for required in [
            "observations",
            "actions",
            "rewards",
            "episode_lengths",
            "env_id",
        ] {
            if !npz.has(required) {
                return Err(format!(
                    "missing array `{required}` (found: {})",
                    npz.names().join(", ")
                ));
            }
        }
        let (shape, observations) = npz.floats("observations")?;
        if shape.len() != 2 {
            return Err(format!(
                "`observations` must be 2-D [steps, obs_dim], got shape {shape:?}"
            ));
        }
        let obs_dim = shape[1];
        let actions = match npz.array("actions")? {
            npy::Array {
                shape,
                values: npy::Values::Int(a),
            } => match shape.len() {
                1 => DemoActions::Discrete(a),
                _ => {
                    return Err(format!(
                        "integer `actions` must be 1-D, got shape {shape:?}"
                    ))
                }
            },
            npy::Array {
                shape,
                values: npy::Values::Float(data),
            } => match shape[..] {
                [_] => DemoActions::Continuous { dim: 1, data },
                [_, dim] => DemoActions::Continuous { dim, data },
                _ => return Err(format!("`actions` must be 1-D or 2-D, got shape {shape:?}")),
            },
            _ => return Err("array `actions` must be numeric, not strings".into()),
        };
        let rewards = npz.floats("rewards")?.1;
        let lengths = npz.ints("episode_lengths")?.1;
        if let Some(bad) = lengths.iter().find(|&&l| l <= 0) {
            return Err(format!(
                "`episode_lengths` contains {bad}; every episode needs at least one step"
            ));
        }
        let episode_lengths: Vec<usize> = lengths.iter().map(|&l| l as usize).collect();
        check::lengths_match(&episode_lengths, rewards.len())?;
        let episode_returns = if npz.has("episode_returns") {
            npz.floats("episode_returns")?.1
        } else {
            let mut start = 0;
            episode_lengths
                .iter()
                .map(|&l| {
                    let r = rewards[start..start + l].iter().sum();
                    start += l;
                    r
                })
                .collect()
        };
        let qfi = match npz.has("qfi") {
            true => Some(npz.floats("qfi")?.1),
            false => None,
        };
        let env_id = npz.string("env_id")?;
        let algo = match npz.has("algo") {
            true => npz.string("algo")?,
            false => "unknown".into(),
        };
        let seed = match npz.has("seed") {
            true => npz.ints("seed")?.1.first().copied(),
            false => None,
        };
        let mut flags = |name: &str| -> Result<Option<Vec<bool>>, String> {
            if !npz.has(name) {
                return Ok(None);
            }
            let v = npz.ints(name)?.1;
            match v.iter().position(|&x| x != 0 && x != 1) {
                Some(k) => Err(format!(
                    "`{name}` entry {k} is {}, not a flag (0/1, false/true)",
                    v[k]
                )),
                None => Ok(Some(v.iter().map(|&x| x == 1).collect())),
            }
        };
        let terminated = flags("terminated")?;
        let truncated = flags("truncated")?;
        let demos = Self {
            env_id,
            algo,
            seed,
            obs_dim,
            observations,
            actions,
            rewards,
            episode_lengths,
            episode_returns,
            qfi,
            terminated,
            truncated,
        };
        demos.validate()?;
        Ok(demos)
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
        assert_eq!(d.terminated, Some(vec![true, true]));
        assert_eq!(d.truncated, Some(vec![false, false]));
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
        assert_eq!((&d.terminated, &d.truncated), (&None, &None));
        assert_eq!(d.algo, "unknown");
        assert_eq!(d.actions, DemoActions::Discrete(vec![1, 0]));
        assert_eq!(d.episode_returns, vec![2.0]);
        assert_eq!(d.observation(1), &[1.5, 2.0]);
        Ok(())
    }
}
