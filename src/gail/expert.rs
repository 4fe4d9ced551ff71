//! Expert demonstrations as the discriminator sees them.
//!
//! Reads the `.npz` schema of `qgail expert` ([`Demonstrations`], `docs/expert-npz.md`),
//! checks it was recorded on the environment being trained and holds sane values
//! ([`Demonstrations::validate_for`]: finite, within the task's bounds), and turns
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
use crate::envs::Space;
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
    let probe = crate::tasks::make(env_id)?;
    demos
        .validate_for(&probe.observation_space(), action)
        .map_err(|e| anyhow::anyhow!("expert file {file}: {e}"))?;
    let limit = crate::tasks::time_limit(env_id);
    let mut pairs = Pairs::new(obs_dim, action.dim());
    let (mut k, mut n_term) = (0, 0);
    for &len in &demos.episode_lengths[..episodes] {
        for _ in 0..len {
            let a = demos.action(k);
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
