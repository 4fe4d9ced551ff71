//! Expert demonstrations as the discriminator sees them.
//!
//! Reads the `.npz` schema of `qgail expert` (observations `[N, obs_dim]`, actions `[N]` or
//! `[N, act_dim]`, episode boundaries, per-episode returns and the environment id) and turns
//! the first `episodes` episodes into [`Pairs`], with one absorbing pair after every episode
//! that truly terminated (not truncated by the time limit) when absorbing states are on.

use std::fs::File;
use std::path::Path;

use anyhow::{bail, Context, Result};
use ndarray::{Array1, Array2, Ix1, Ix2, OwnedRepr};
use ndarray_npy::NpzReader;

use super::discriminator::Pairs;
use crate::envs::{Action, Space};

/// Loaded demonstrations.
#[derive(Clone, Debug)]
pub struct ExpertData {
    pub env_id: String,
    pub pairs: Pairs,
    pub episodes: usize,
    /// Mean true return of the episodes used.
    pub mean_return: f64,
    /// Episodes among them that terminated (rather than hit the time limit).
    pub terminated: usize,
}

fn read_f64_2(npz: &mut NpzReader<File>, name: &str) -> Result<Array2<f64>> {
    if let Ok(a) = npz.by_name::<OwnedRepr<f64>, Ix2>(name) {
        return Ok(a);
    }
    let a = npz
        .by_name::<OwnedRepr<f32>, Ix2>(name)
        .with_context(|| format!("array `{name}` (2-D float)"))?;
    Ok(a.mapv(f64::from))
}

fn read_f64_1(npz: &mut NpzReader<File>, name: &str) -> Result<Array1<f64>> {
    if let Ok(a) = npz.by_name::<OwnedRepr<f64>, Ix1>(name) {
        return Ok(a);
    }
    if let Ok(a) = npz.by_name::<OwnedRepr<f32>, Ix1>(name) {
        return Ok(a.mapv(f64::from));
    }
    if let Ok(a) = npz.by_name::<OwnedRepr<i64>, Ix1>(name) {
        return Ok(a.mapv(|x| x as f64));
    }
    let a = npz
        .by_name::<OwnedRepr<i32>, Ix1>(name)
        .with_context(|| format!("array `{name}` (1-D number)"))?;
    Ok(a.mapv(f64::from))
}

fn read_bool_1(npz: &mut NpzReader<File>, name: &str) -> Result<Vec<bool>> {
    if let Ok(a) = npz.by_name::<OwnedRepr<bool>, Ix1>(name) {
        return Ok(a.to_vec());
    }
    Ok(read_f64_1(npz, name)?.iter().map(|&x| x != 0.0).collect())
}

fn read_text(npz: &mut NpzReader<File>, name: &str) -> Option<String> {
    let a = npz.by_name::<OwnedRepr<u8>, Ix1>(name).ok()?;
    String::from_utf8(a.to_vec()).ok()
}

/// Load `path` for environment `env_id` with the given spaces.
///
/// `max_episodes = 0` uses every episode. `absorbing` appends absorbing pairs after
/// terminated episodes.
pub fn load_expert(
    path: &Path,
    env_id: &str,
    obs_dim: usize,
    action: &Space,
    max_episodes: usize,
    absorbing: bool,
) -> Result<ExpertData> {
    let file =
        File::open(path).with_context(|| format!("cannot open expert file {}", path.display()))?;
    let mut npz = NpzReader::new(file)
        .with_context(|| format!("{} is not an .npz archive", path.display()))?;
    let names = npz
        .names()
        .with_context(|| format!("cannot list {}", path.display()))?;
    let has = |n: &str| names.iter().any(|x| x == n || x == &format!("{n}.npy"));
    let file_env = read_text(&mut npz, "env_id").unwrap_or_default();
    if !file_env.is_empty() && file_env != env_id {
        bail!("expert file {} holds demonstrations for `{file_env}`, but the config trains `{env_id}`", path.display());
    }
    let obs = read_f64_2(&mut npz, "observations")
        .with_context(|| format!("expert file {}", path.display()))?;
    if obs.ncols() != obs_dim {
        bail!(
            "expert file {}: observations have {} columns, {env_id} observations have {obs_dim}",
            path.display(),
            obs.ncols()
        );
    }
    let n = obs.nrows();
    let actions: Vec<Action> = match action {
        Space::Discrete { n: k } => {
            let a = read_f64_1(&mut npz, "actions")
                .with_context(|| format!("expert file {}", path.display()))?;
            let mut out = Vec::with_capacity(a.len());
            for &x in &a {
                if x < 0.0 || x >= *k as f64 || x.fract() != 0.0 {
                    bail!(
                        "expert file {}: action {x} is not one of 0..{k} for {env_id}",
                        path.display()
                    );
                }
                out.push(Action::Discrete(x as usize));
            }
            out
        }
        Space::Box { low, .. } => {
            let a = read_f64_2(&mut npz, "actions")
                .with_context(|| format!("expert file {}", path.display()))?;
            if a.ncols() != low.len() {
                bail!(
                    "expert file {}: actions have {} columns, {env_id} needs {}",
                    path.display(),
                    a.ncols(),
                    low.len()
                );
            }
            a.rows()
                .into_iter()
                .map(|r| Action::Continuous(r.to_vec()))
                .collect()
        }
    };
    if actions.len() != n {
        bail!(
            "expert file {}: {} observations but {} actions",
            path.display(),
            n,
            actions.len()
        );
    }
    let lengths: Vec<usize> = if has("episode_lengths") {
        read_f64_1(&mut npz, "episode_lengths")?
            .iter()
            .map(|&x| x as usize)
            .collect()
    } else if has("episode_starts") {
        let s: Vec<usize> = read_f64_1(&mut npz, "episode_starts")?
            .iter()
            .map(|&x| x as usize)
            .collect();
        s.iter()
            .enumerate()
            .map(|(i, &a)| s.get(i + 1).copied().unwrap_or(n) - a)
            .collect()
    } else {
        bail!(
            "expert file {}: no episode boundaries (`episode_lengths` or `episode_starts`)",
            path.display()
        );
    };
    if lengths.iter().sum::<usize>() != n {
        bail!(
            "expert file {}: episode lengths sum to {}, but there are {n} steps",
            path.display(),
            lengths.iter().sum::<usize>()
        );
    }
    let returns = if has("episode_returns") {
        read_f64_1(&mut npz, "episode_returns")?.to_vec()
    } else {
        vec![f64::NAN; lengths.len()]
    };
    let terminated = if has("terminated") {
        read_bool_1(&mut npz, "terminated")?
    } else {
        vec![false; lengths.len()]
    };
    if returns.len() != lengths.len() || terminated.len() != lengths.len() {
        bail!(
            "expert file {}: per-episode arrays disagree on the number of episodes",
            path.display()
        );
    }
    let episodes = if max_episodes == 0 {
        lengths.len()
    } else {
        max_episodes.min(lengths.len())
    };
    if episodes == 0 {
        bail!("expert file {} has no episodes", path.display());
    }
    let mut pairs = Pairs::new(obs_dim, action.dim());
    let mut start = 0;
    let mut n_term = 0;
    for e in 0..episodes {
        for t in start..start + lengths[e] {
            let row: Vec<f64> = obs.row(t).to_vec();
            if row.iter().any(|x| !x.is_finite()) {
                bail!(
                    "expert file {}: observation {t} is not finite",
                    path.display()
                );
            }
            pairs.push(&row, &actions[t], action);
        }
        if terminated[e] {
            n_term += 1;
            if absorbing {
                pairs.push_absorbing();
            }
        }
        start += lengths[e];
    }
    let mean_return = returns[..episodes].iter().sum::<f64>() / episodes as f64;
    Ok(ExpertData {
        env_id: env_id.into(),
        pairs,
        episodes,
        mean_return,
        terminated: n_term,
    })
}
