//! Expert demonstrations as the discriminator sees them.
//!
//! Reads the `.npz` schema of `qgail expert` ([`Demonstrations`], `docs/expert-npz.md`),
//! checks it was recorded on the environment being trained and holds sane values
//! ([`Demonstrations::validate_for`]: finite, within the task's bounds), and turns
//! the first `episodes` episodes into [`Pairs`], with one absorbing pair after every episode
//! that truly terminated when absorbing states are on. An episode terminated when the file's
//! `terminated` flag says so; a file without flags (written before they existed, or by
//! another tool) has an episode count as terminated when it is shorter than the task's time
//! limit ([`crate::tasks::TaskId::time_limit`]); episodes of the sensor always run to the
//! horizon.
//!
//! Which file a config's `expert` names ([`expert_path`]): the value every preset has,
//! `experts/<env>.npz`, names the task's expert in the experts cache ([`experts_dir`]:
//! `--experts-dir`, else `$QGAIL_EXPERTS`, else the user data directory's `qgail/experts`),
//! as the file `<env>__<algo>__<seed>.npz` of the config's environment, expert algorithm and
//! expert seed; any other value is a path, relative to the working directory (so
//! `./experts/<env>.npz` is the working directory's file of that name).
//! [`ensure_expert`] records the file first if it is missing, with the task's expert
//! ([`crate::rl::experts`]); [`file_checksum`] is what a run's `config.toml` pins it by.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use super::config::{ConfigError, ExpertChoice, GailConfig};
use super::pairs::Pairs;
use super::run_dir::RunLock;
use crate::envs::Space;
use crate::failure::BadInput;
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

/// The environment variable that names the experts cache (below `--experts-dir`).
pub const EXPERTS_DIR_VAR: &str = "QGAIL_EXPERTS";

/// Fewest episodes recorded into the cache, so that one cached file serves every preset
/// (they all use 100) whatever `expert_episodes` the run that recorded it asked for.
const CACHE_EPISODES: usize = 100;

/// The experts cache: `explicit` (the CLI's `--experts-dir`), else `$QGAIL_EXPERTS`, else
/// the platform's user data directory + `qgail/experts` (on Linux `$XDG_DATA_HOME/qgail/experts`
/// or `~/.local/share/qgail/experts`; on macOS `~/Library/Application Support/qgail/experts`;
/// on Windows `%APPDATA%\qgail\experts`).
pub fn experts_dir(explicit: Option<&Path>) -> Result<PathBuf> {
    if let Some(dir) = explicit {
        return Ok(dir.to_path_buf());
    }
    if let Some(dir) = std::env::var_os(EXPERTS_DIR_VAR).filter(|v| !v.is_empty()) {
        return Ok(PathBuf::from(dir));
    }
    match dirs::data_dir() {
        Some(data) => Ok(data.join("qgail").join("experts")),
        None => bail!(BadInput(format!("no user data directory (HOME is not set): name the experts cache with --experts-dir DIR or {EXPERTS_DIR_VAR}=DIR"))),
    }
}

/// The cache's file name of a task's expert: `<env>__<algo>__<seed>.npz`.
pub fn cached_name(env: &str, algo: ExpertAlgo, seed: u64) -> String {
    format!("{env}__{}__{seed}.npz", algo.name())
}

/// Whether the config's `expert` is the presets' name of the cached expert,
/// `experts/<env>.npz` for its own environment.
pub fn is_cache_name(cfg: &GailConfig) -> bool {
    cfg.expert == format!("experts/{}.npz", cfg.env)
}

/// The expert file `cfg` uses, as an absolute path: the cache's entry (in `experts_dir`,
/// see [`experts_dir`] for `None`) when `expert` is the presets' `experts/<env>.npz`, else
/// `expert` itself (relative to the working directory).
pub fn expert_path(cfg: &GailConfig, experts_dir: Option<&Path>) -> Result<PathBuf> {
    let path = if is_cache_name(cfg) {
        self::experts_dir(experts_dir)?.join(cached_name(
            &cfg.env,
            expert_algo(cfg),
            cfg.expert_seed,
        ))
    } else {
        PathBuf::from(&cfg.expert)
    };
    std::path::absolute(&path).with_context(|| format!("expert file {}", path.display()))
}

/// The lock file beside an expert file while a process records it: `FILE.npz.lock`.
pub fn recording_lock(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".lock");
    path.with_file_name(name)
}

/// Record `cfg`'s expert into `path` if no file is there yet; `progress` sees the training.
/// Returns whether it recorded. The cache's entries get at least 100 episodes.
///
/// Processes that need the same missing file record it once: the recorder holds the lock
/// [`recording_lock`] (never through a link) for as long as it records, another process
/// waits for it (`progress` says so) and then uses the file it wrote; every file of the
/// recording is written atomically, so the `.npz` appears whole or not at all.
pub fn ensure_expert(cfg: &GailConfig, path: &Path, progress: Progress<'_>) -> Result<bool> {
    if path.is_file() {
        return Ok(false);
    }
    if crate::tasks::task(&cfg.env).is_ok_and(|t| t.is_custom()) {
        bail!(BadInput(format!(
            "expert file {} is missing, and `{}` is a task registered from outside qgail, which has no built-in expert to record one: give its demonstrations (Python: train(env=..., demonstrations=...)) or name a .npz file as `expert`",
            path.display(),
            cfg.env
        )));
    }
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the experts directory {}", dir.display()))?;
    }
    let lock_path = recording_lock(path);
    let _lock = RunLock::wait_file(&lock_path, &mut |pid| {
        progress(
            0,
            0,
            &format!(
                "waiting for another qgail process (pid {pid}) recording {}",
                path.display()
            ),
        )
    })?;
    if path.is_file() {
        // Recorded by the process this one waited for.
        return Ok(false);
    }
    let asked = if cfg.expert_episodes == 0 {
        CACHE_EPISODES
    } else {
        cfg.expert_episodes
    };
    let spec = ExpertSpec {
        env: cfg.env.clone(),
        algo: expert_algo(cfg),
        episodes: if is_cache_name(cfg) {
            asked.max(CACHE_EPISODES)
        } else {
            asked
        },
        out: path.to_path_buf(),
        seed: cfg.expert_seed,
        from: None,
        sets: Vec::new(),
        env_set: Vec::new(),
        stochastic: false,
    };
    record(&spec, progress).with_context(|| format!("recording the expert for {}", cfg.env))?;
    Ok(true)
}

/// A cheap checksum of a file's bytes: `fnv1a64:` and 16 hex digits of its 64-bit FNV-1a hash
/// (change detection, not security).
pub fn file_checksum(path: &Path) -> Result<String> {
    let bytes = crate::limits::read_file(path)
        .with_context(|| format!("reading the expert file {}", path.display()))?;
    Ok(format!("fnv1a64:{:016x}", fnv1a64(&bytes)))
}

/// 64-bit FNV-1a (offset basis 0xcbf29ce484222325, prime 0x100000001b3).
fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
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
        bail!(BadInput(format!(
            "expert file {file} holds demonstrations for `{}`, but the config trains `{env_id}`",
            demos.env_id
        )));
    }
    if demos.obs_dim != obs_dim {
        bail!(BadInput(format!("expert file {file}: observations have {} columns, {env_id} observations have {obs_dim}", demos.obs_dim)));
    }
    let available = demos.num_episodes();
    if available == 0 {
        bail!(BadInput(format!("expert file {file} has no episodes")));
    }
    if max_episodes > available {
        return Err(ConfigError::Invalid {
            key: "expert_episodes".into(),
            reason: format!(
                "{max_episodes} episodes asked for, but {file} holds {available} (use 0 for all)"
            ),
        }
        .into());
    }
    let episodes = if max_episodes == 0 {
        available
    } else {
        max_episodes
    };
    let task = crate::tasks::task(env_id)?;
    demos
        .validate_for(&task.observation_space(), action)
        .map_err(|e| BadInput(format!("expert file {file}: {e}")))?;
    let limit = task.time_limit();
    let mut pairs = Pairs::new(obs_dim, action.dim());
    let (mut k, mut n_term) = (0, 0);
    for (e, &len) in demos.episode_lengths[..episodes].iter().enumerate() {
        for _ in 0..len {
            let a = demos.action(k);
            pairs.push(demos.observation(k), &a, action);
            k += 1;
        }
        // The file's flag where it has one, else the time-limit rule (module docs).
        let terminated = match &demos.terminated {
            Some(flags) => flags[e],
            None => limit.is_some_and(|l| len < l),
        };
        if terminated {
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

    #[test]
    fn fnv1a64_matches_known_values() {
        // The FNV test vectors for "", "a" and "foobar"; reproduced in Python with
        // h = 0xcbf29ce484222325; for c in b: h = ((h ^ c) * 0x100000001b3) % 2**64
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn the_presets_name_resolves_to_the_cache_and_anything_else_is_a_path() {
        let dir = Path::new("/tmp/qgail-cache");
        let mut cfg = GailConfig::default();
        let cached = expert_path(&cfg, Some(dir)).unwrap();
        assert_eq!(cached, dir.join("CartPole-v1__ppo__0.npz"));
        cfg.env = "MountainCar-v0".into();
        cfg.expert = "experts/MountainCar-v0.npz".into();
        cfg.expert_seed = 1;
        let cached = expert_path(&cfg, Some(dir)).unwrap();
        assert_eq!(cached, dir.join("MountainCar-v0__dqn__1.npz"));
        let cwd = std::env::current_dir().unwrap();
        for path in [
            "./experts/MountainCar-v0.npz",
            "experts/CartPole-v1.npz",
            "mine.npz",
        ] {
            cfg.expert = path.into();
            assert_eq!(
                expert_path(&cfg, Some(dir)).unwrap(),
                std::path::absolute(cwd.join(path)).unwrap()
            );
        }
        cfg.expert = "/data/e.npz".into();
        assert_eq!(
            expert_path(&cfg, Some(dir)).unwrap(),
            Path::new("/data/e.npz")
        );
    }
}
