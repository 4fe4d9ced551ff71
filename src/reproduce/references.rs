//! The reference levels of the figures, computed by the project itself: the expert's mean
//! return (from its demonstrations file) and, for the sensor, the GRAPE optimum and the
//! no-control QFI of the same piecewise-constant problem (cached in the study's folder).

use std::path::Path;

use anyhow::{Context, Result};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use qgail_core::gail::config::GailConfig;
use qgail_core::rl::demos::Demonstrations;
use qgail_core::sensor::{ControlTask, GrapeOptions};

/// The expert's level: its demonstrations' mean return (the final QFI for the sensor), if
/// the file is there (a preset's expert is the one in the default experts cache).
pub fn expert_level(cfg: &GailConfig) -> Option<f64> {
    let path = qgail_core::gail::expert::expert_path(cfg, None).ok()?;
    let d = Demonstrations::load(&path).ok()?;
    if cfg.is_sensor() {
        let q = d.qfi.as_ref()?;
        let mut k = 0;
        let finals: Vec<f64> = d
            .episode_lengths
            .iter()
            .map(|&len| {
                k += len;
                q[k - 1]
            })
            .collect();
        return Some(finals.iter().sum::<f64>() / finals.len() as f64);
    }
    Some(d.mean_return())
}

/// The state–action pairs a run of `cfg` imitates (appendix C's count): the steps of the
/// first `expert_episodes` episodes of its expert file (all of them at 0), if the file is
/// there.
pub fn expert_pairs(cfg: &GailConfig) -> Option<usize> {
    let path = qgail_core::gail::expert::expert_path(cfg, None).ok()?;
    let d = Demonstrations::load(&path).ok()?;
    let lens = &d.episode_lengths;
    let n = match cfg.expert_episodes {
        0 => lens.len(),
        k => k.min(lens.len()),
    };
    Some(lens[..n].iter().sum())
}

/// GRAPE's optimum of a sensor task.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grape {
    pub qfi: f64,
    pub no_control_qfi: f64,
    /// One row per step, one column per control.
    pub controls: Vec<Vec<f64>>,
}

impl Grape {
    /// GRAPE on `cfg`'s sensor (default options, seed 0), cached as
    /// `out/grape_<env>.json` so a study computes it once.
    pub fn cached(cfg: &GailConfig, out: &Path) -> Result<Self> {
        Self::cached_task(out, &cfg.env, || {
            Ok(qgail_core::sensor::make_env(&cfg.env)?.sensor().clone())
        })
    }

    /// GRAPE (default options, seed 0) on the task `task` builds, cached as
    /// `out/grape_<name>.json` (the evidence carries every such file).
    pub fn cached_task<T: ControlTask>(
        out: &Path,
        name: &str,
        task: impl FnOnce() -> Result<T>,
    ) -> Result<Self> {
        cached_json(out, name, || {
            let r = qgail_core::sensor::grape(&task()?, &GrapeOptions::default())?;
            Ok(Grape {
                qfi: r.qfi,
                no_control_qfi: r.no_control_qfi,
                controls: r.controls,
            })
        })
    }
}

/// The value cached as `out/grape_<name>.json`, computed and written there when that file is
/// missing or unreadable (`name` holds no `/`, so the evidence carries the file).
pub fn cached_json<V: Serialize + DeserializeOwned>(
    out: &Path,
    name: &str,
    compute: impl FnOnce() -> Result<V>,
) -> Result<V> {
    let path = out.join(format!("grape_{name}.json"));
    if let Ok(text) = std::fs::read_to_string(&path) {
        if let Ok(v) = serde_json::from_str(&text) {
            return Ok(v);
        }
    }
    let v = compute()?;
    std::fs::create_dir_all(out)?;
    qgail_core::nn::checkpoint::write_atomic(&path, serde_json::to_string(&v)?.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(v)
}

/// What "solves" means on a classic task, from outside the paper: Gymnasium's registered
/// `reward_threshold` of the environment (`gymnasium.spec(id).reward_threshold`:
/// CartPole-v1 475, MountainCar-v0 −110, Acrobot-v1 −100), and table B1's optimal return
/// beside it (500, −110, −81.12). `None` for other tasks.
pub fn solved(env: &str) -> Option<(f64, f64)> {
    match env {
        "CartPole-v1" => Some((475.0, 500.0)),
        "MountainCar-v0" => Some((-110.0, -110.0)),
        "Acrobot-v1" => Some((-100.0, -81.12)),
        _ => None,
    }
}

/// "Reaches the GRAPE optimum" on the sensor: final QFI ≥ this fraction of GRAPE's.
pub const GRAPE_FRACTION: f64 = 0.98;
