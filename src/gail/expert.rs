//! Expert demonstrations as the discriminator sees them.
//!
//! Reads the `.npz` schema of `qgail expert` ([`Demonstrations`], `docs/expert-npz.md`),
//! checks it was recorded on the environment being trained, and turns the first `episodes`
//! episodes into [`Pairs`], with one absorbing pair after every episode that truly
//! terminated when absorbing states are on. The schema has no per-episode termination
//! flag, so an episode counts as terminated when it is shorter than the task's time limit
//! ([`time_limit`]); episodes of the sensor always run to the horizon (truncated).
//!
//! [`ensure_expert`] records the file first if it is missing, with the task's expert
//! (`expert_algo`, or the paper's choice: PPO for CartPole-v1 and Acrobot-v1, DQN for
//! MountainCar-v0, A3C+PPO for the sensor).

use std::path::Path;

use anyhow::{bail, Context, Result};

use super::config::GailConfig;
use super::discriminator::Pairs;
use crate::cli::expert::{ExpertAlgo, ExpertArgs};
use crate::envs::Space;
use crate::rl::demos::Demonstrations;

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

/// Gymnasium's time limit of a classic-control task (`None` for the sensor, whose episodes
/// always run to the horizon).
pub fn time_limit(env_id: &str) -> Option<usize> {
    match env_id {
        "CartPole-v1" | "Acrobot-v1" => Some(500),
        "MountainCar-v0" => Some(200),
        _ => None,
    }
}

/// The expert algorithm the paper uses for a task (section 5, table D1).
pub fn default_expert_algo(env_id: &str) -> ExpertAlgo {
    match env_id {
        "MountainCar-v0" => ExpertAlgo::Dqn,
        id if id.starts_with("sensor") => ExpertAlgo::A3cPpo,
        _ => ExpertAlgo::Ppo,
    }
}

/// Record the preset's expert file with `qgail expert` if it does not exist yet.
pub fn ensure_expert(cfg: &GailConfig, quiet: bool) -> Result<()> {
    let path = Path::new(&cfg.expert);
    if path.is_file() {
        return Ok(());
    }
    let algo = match cfg.expert_algo.as_str() {
        "auto" => default_expert_algo(&cfg.env),
        "ppo" => ExpertAlgo::Ppo,
        "dqn" => ExpertAlgo::Dqn,
        "a3c-ppo" => ExpertAlgo::A3cPpo,
        "grape" => ExpertAlgo::Grape,
        other => bail!("config key `expert_algo`: unknown expert `{other}`"),
    };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    if !quiet {
        eprintln!(
            "{}: expert file {} is missing; recording it with `qgail expert --algo {}`",
            cfg.env,
            path.display(),
            algo.name()
        );
    }
    let episodes = if cfg.expert_episodes == 0 {
        100
    } else {
        cfg.expert_episodes
    };
    let args = ExpertArgs {
        env: cfg.env.clone(),
        algo,
        episodes,
        out: path.to_path_buf(),
        seed: cfg.expert_seed,
        from: None,
        set: Vec::new(),
        env_set: Vec::new(),
        stochastic: false,
        quiet,
    };
    crate::cli::expert::run(args)
        .with_context(|| format!("recording the expert for {}", cfg.env))?;
    if !path.is_file() {
        bail!("`qgail expert` did not write {}", path.display());
    }
    Ok(())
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
    let demos = Demonstrations::load(path)?;
    if demos.env_id != env_id {
        bail!(
            "expert file {} holds demonstrations for `{}`, but the config trains `{env_id}`",
            path.display(),
            demos.env_id
        );
    }
    if demos.obs_dim != obs_dim {
        bail!(
            "expert file {}: observations have {} columns, {env_id} observations have {obs_dim}",
            path.display(),
            demos.obs_dim
        );
    }
    let episodes = if max_episodes == 0 {
        demos.num_episodes()
    } else {
        max_episodes.min(demos.num_episodes())
    };
    if episodes == 0 {
        bail!("expert file {} has no episodes", path.display());
    }
    let limit = time_limit(env_id);
    let mut pairs = Pairs::new(obs_dim, action.dim());
    let mut k = 0;
    let mut n_term = 0;
    for &len in &demos.episode_lengths[..episodes] {
        for _ in 0..len {
            let a = demos.action(k);
            match (&a, action) {
                (crate::envs::Action::Discrete(i), Space::Discrete { n }) if i >= n => {
                    bail!(
                        "expert file {}: action {i} at step {k} is not one of 0..{n} for {env_id}",
                        path.display()
                    )
                }
                (crate::envs::Action::Continuous(v), Space::Box { low, .. })
                    if v.len() != low.len() =>
                {
                    bail!(
                        "expert file {}: actions have {} components, {env_id} needs {}",
                        path.display(),
                        v.len(),
                        low.len()
                    )
                }
                (crate::envs::Action::Discrete(_), Space::Box { .. })
                | (crate::envs::Action::Continuous(_), Space::Discrete { .. }) => {
                    bail!(
                        "expert file {}: action type does not match {env_id}'s action space",
                        path.display()
                    )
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
