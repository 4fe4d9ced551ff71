//! Expert demonstrations as the discriminator sees them.
//!
//! Reads the `.npz` schema of `qgail expert` ([`Demonstrations`], `docs/expert-npz.md`),
//! checks it was recorded on the environment being trained and holds sane values, and turns
//! the first `episodes` episodes into [`Pairs`], with one absorbing pair after every episode
//! that truly terminated when absorbing states are on. The schema has no per-episode
//! termination flag, so an episode counts as terminated when it is shorter than the task's
//! time limit ([`crate::tasks::time_limit`]); episodes of the sensor always run to the horizon.
//!
//! [`ensure_expert`] records the file first if it is missing, with the task's expert
//! ([`crate::rl::experts`]).

use std::path::Path;

use anyhow::{bail, Context, Result};

use super::config::{ExpertChoice, GailConfig};
use super::pairs::Pairs;
use crate::envs::{Action, Space};
use crate::rl::demos::Demonstrations;
use crate::rl::experts::{record, ExpertAlgo, ExpertSpec, Progress};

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

/// The expert algorithm a config asks for.
pub fn expert_algo(cfg: &GailConfig) -> ExpertAlgo {
    match cfg.expert_algo {
        ExpertChoice::Auto => ExpertAlgo::paper_choice(&cfg.env),
        ExpertChoice::Ppo => ExpertAlgo::Ppo,
        ExpertChoice::Dqn => ExpertAlgo::Dqn,
        ExpertChoice::A3cPpo => ExpertAlgo::A3cPpo,
        ExpertChoice::Grape => ExpertAlgo::Grape,
    }
}

/// Record the preset's expert file if it does not exist yet; `progress` sees the training.
pub fn ensure_expert(cfg: &GailConfig, progress: Progress<'_>) -> Result<()> {
    let path = Path::new(&cfg.expert);
    if path.is_file() {
        return Ok(());
    }
    let spec = ExpertSpec {
        env: cfg.env.clone(),
        algo: expert_algo(cfg),
        episodes: if cfg.expert_episodes == 0 {
            100
        } else {
            cfg.expert_episodes
        },
        out: path.to_path_buf(),
        seed: cfg.expert_seed,
        from: None,
        sets: Vec::new(),
        env_set: Vec::new(),
        stochastic: false,
    };
    record(&spec, progress).with_context(|| format!("recording the expert for {}", cfg.env))?;
    Ok(())
}

/// The row of the first observation whose distance from its column's median exceeds 10⁴ times
/// the column's robust scale (and 10³ in absolute value): a value no trajectory of the task
/// produces, such as a corrupted entry.
fn extreme_row(demos: &Demonstrations) -> Option<(usize, usize, f64)> {
    let (d, n) = (demos.obs_dim, demos.num_steps());
    for j in 0..d {
        let mut col: Vec<f64> = (0..n).map(|k| demos.observations[k * d + j]).collect();
        col.sort_by(f64::total_cmp);
        let median = col[n / 2];
        let mut dev: Vec<f64> = col.iter().map(|x| (x - median).abs()).collect();
        dev.sort_by(f64::total_cmp);
        let scale = dev[n / 2] + 1e-3 * median.abs() + 1e-6;
        for k in 0..n {
            let x = demos.observations[k * d + j];
            if x.abs() > 1e3 && (x - median).abs() > 1e4 * scale {
                return Some((k, j, x));
            }
        }
    }
    None
}

/// Load `path` for environment `env_id` with the given spaces.
///
/// `max_episodes = 0` uses every episode; asking for more episodes than the file holds is an
/// error. `absorbing` appends absorbing pairs after terminated episodes.
pub fn load_expert(
    path: &Path,
    env_id: &str,
    obs_dim: usize,
    action: &Space,
    max_episodes: usize,
    absorbing: bool,
) -> Result<ExpertData> {
    let demos = Demonstrations::load(path)?;
    let file = path.display();
    if demos.env_id != env_id {
        bail!(
            "expert file {file} holds demonstrations for `{}`, but the config trains `{env_id}`",
            demos.env_id
        );
    }
    if demos.obs_dim != obs_dim {
        bail!("expert file {file}: observations have {} columns, {env_id} observations have {obs_dim}", demos.obs_dim);
    }
    let available = demos.num_episodes();
    if available == 0 {
        bail!("expert file {file} has no episodes");
    }
    if max_episodes > available {
        bail!("config key `expert_episodes`: {max_episodes} episodes asked for, but {file} holds {available} (use 0 for all)");
    }
    let episodes = if max_episodes == 0 {
        available
    } else {
        max_episodes
    };
    if let Some(k) = demos.observations.iter().position(|x| !x.is_finite()) {
        bail!(
            "expert file {file}: array `observations` row {} holds {}",
            k / obs_dim,
            demos.observations[k]
        );
    }
    if let Some((row, col, x)) = extreme_row(&demos) {
        bail!("expert file {file}: array `observations` row {row}, column {col} holds {x:e}, far outside every other value of that column");
    }
    let limit = crate::tasks::time_limit(env_id);
    let mut pairs = Pairs::new(obs_dim, action.dim());
    let (mut k, mut n_term) = (0, 0);
    for &len in &demos.episode_lengths[..episodes] {
        for _ in 0..len {
            let a = demos.action(k);
            match (&a, action) {
                (Action::Discrete(i), Space::Discrete { n }) if i >= n => {
                    bail!("expert file {file}: array `actions` row {k} is {i}, not one of 0..{n} for {env_id}")
                }
                (Action::Continuous(v), Space::Box { low, .. }) if v.len() != low.len() => {
                    bail!(
                        "expert file {file}: actions have {} components, {env_id} needs {}",
                        v.len(),
                        low.len()
                    )
                }
                (Action::Continuous(v), _) if v.iter().any(|x| !x.is_finite()) => {
                    bail!("expert file {file}: array `actions` row {k} holds a non-finite value")
                }
                (Action::Discrete(_), Space::Box { .. })
                | (Action::Continuous(_), Space::Discrete { .. }) => {
                    bail!("expert file {file}: action type does not match {env_id}'s action space")
                }
                _ => {}
            }
            pairs.push(demos.observation(k), &a, action);
            k += 1;
        }
        if limit.is_some_and(|l| len < l) {
            n_term += 1;
            if absorbing {
                pairs.push_absorbing();
            }
        }
    }
    let mean_return = demos.episode_returns[..episodes].iter().sum::<f64>() / episodes as f64;
    Ok(ExpertData {
        env_id: env_id.into(),
        pairs,
        episodes,
        mean_return,
        terminated: n_term,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::demos::DemoActions;

    fn demos(obs: Vec<f64>) -> Demonstrations {
        let n = obs.len();
        Demonstrations {
            env_id: "MountainCar-v0".into(),
            algo: "test".into(),
            seed: None,
            obs_dim: 1,
            observations: obs,
            actions: DemoActions::Discrete(vec![0; n]),
            rewards: vec![-1.0; n],
            episode_lengths: vec![n],
            episode_returns: vec![-(n as f64)],
            qfi: None,
        }
    }

    #[test]
    fn an_extreme_outlier_is_found_and_ordinary_spread_is_not() {
        let ok: Vec<f64> = (0..200).map(|i| (i as f64 * 0.1).sin() * 0.07).collect();
        assert_eq!(extreme_row(&demos(ok.clone())), None);
        let mut bad = ok;
        bad[37] = 1e200;
        assert_eq!(extreme_row(&demos(bad)), Some((37, 0, 1e200)));
        let wide: Vec<f64> = (0..200).map(|i| i as f64 * 50.0).collect();
        assert_eq!(extreme_row(&demos(wide)), None);
    }
}
