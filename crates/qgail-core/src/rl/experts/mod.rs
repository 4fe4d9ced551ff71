//! Experts: train (or load) an expert of the paper's kind for a task and record its
//! demonstrations (section 5, table D1: PPO for CartPole-v1 and Acrobot-v1, DQN for
//! MountainCar-v0, A3C+PPO for the quantum sensor; GRAPE's optimal controls as a fourth).
//!
//! [`record`] writes, next to `out = FILE.npz`:
//! - `FILE.npz` — the demonstrations (schema: `docs/expert-npz.md`);
//! - `FILE.safetensors` — the expert checkpoint (reload with [`ExpertSpec::from`]);
//! - `FILE.metrics.csv` — one line per training iteration (or evaluation, for DQN);
//! - `FILE.json` — summary: mean return, wall time and environment steps of training.

mod a3c;
mod dqn;
mod grape;
mod ppo;
mod spec;

use std::path::PathBuf;

use anyhow::{bail, Context};
use serde::Serialize;

use super::demos::Demonstrations;
use super::episodes::{run_episodes, EpisodeOptions};
pub use spec::{check_output, sibling, ExpertAlgo, ExpertSpec, Progress};
use spec::{env_maker, single_threaded_matmuls};

/// What [`record`] wrote (also its `FILE.json`).
#[derive(Clone, Debug, Serialize)]
pub struct ExpertReport {
    pub env_id: String,
    pub algo: String,
    pub episodes: usize,
    pub mean_return: f64,
    pub std_return: f64,
    pub mean_final_qfi: Option<f64>,
    pub train_wall_seconds: f64,
    pub train_env_steps: u64,
    pub out: PathBuf,
}

/// Train (or load) the expert of `spec`, record its episodes and write the four files.
/// `progress` sees the training's advance.
pub fn record(spec: &ExpertSpec, progress: Progress<'_>) -> anyhow::Result<ExpertReport> {
    if spec.episodes == 0 || spec.episodes > super::episodes::MAX_EPISODES {
        bail!(crate::failure::BadInput(format!(
            "--episodes must be in 1..={}, got {}",
            super::episodes::MAX_EPISODES,
            spec.episodes
        )));
    }
    crate::tasks::make_with(&spec.env, &spec.env_set)?;
    check_output(&spec.out)?;
    single_threaded_matmuls();
    let mut trained = match spec.algo {
        ExpertAlgo::Ppo => ppo::train(spec, progress)?,
        ExpertAlgo::Dqn => dqn::train(spec, progress)?,
        ExpertAlgo::A3cPpo => a3c::train(spec, progress)?,
        ExpertAlgo::Grape => grape::train(spec)?,
    };
    if let Some(policy) = &trained.policy {
        let opts = EpisodeOptions {
            episodes: spec.episodes,
            seed: spec.seed.wrapping_add(1_000_003),
            deterministic: !spec.stochastic,
            record: true,
        };
        trained.episodes = run_episodes(&env_maker(spec), policy.as_ref(), &opts)?;
    }
    let demos = Demonstrations::from_episodes(
        &spec.env,
        spec.algo.name(),
        Some(spec.seed as i64),
        &trained.episodes,
    );
    demos.save(&spec.out)?;
    let r = &demos.episode_returns;
    let mean = demos.mean_return();
    let std = (r.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / r.len() as f64).sqrt();
    let report = ExpertReport {
        env_id: spec.env.clone(),
        algo: spec.algo.name().into(),
        episodes: demos.num_episodes(),
        mean_return: mean,
        std_return: std,
        mean_final_qfi: super::episodes::mean_final_qfi(&trained.episodes),
        train_wall_seconds: trained.train_wall_seconds,
        train_env_steps: trained.train_env_steps,
        out: spec.out.clone(),
    };
    let mut summary = serde_json::to_value(&report)?;
    let obj = summary.as_object_mut().expect("a struct is an object");
    obj.insert("seed".into(), spec.seed.into());
    obj.insert("env_set".into(), spec.env_set.clone().into());
    obj.insert("deterministic".into(), (!spec.stochastic).into());
    obj.insert(
        "min_return".into(),
        r.iter().cloned().fold(f64::INFINITY, f64::min).into(),
    );
    obj.insert(
        "reached_target_env_steps".into(),
        trained.reached_target.map(|t| t.0).into(),
    );
    obj.insert(
        "reached_target_wall_seconds".into(),
        trained.reached_target.map(|t| t.1).into(),
    );
    obj.insert(
        "from_checkpoint".into(),
        spec.from.as_ref().map(|p| p.display().to_string()).into(),
    );
    obj.extend(trained.extra);
    crate::nn::checkpoint::write_atomic(
        &sibling(&spec.out, "json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )
    .with_context(|| format!("writing the summary beside {}", spec.out.display()))?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::spec::split_preset;
    use super::*;

    #[test]
    fn output_paths_are_checked_before_training() {
        let dir = tempfile::tempdir().unwrap();
        let e = check_output(dir.path()).unwrap_err().to_string();
        assert!(e.contains("is a directory"), "{e}");
        check_output(&dir.path().join("sub/expert.npz")).unwrap();
        assert!(dir.path().join("sub").is_dir());
        let (p, rest) = split_preset(&["preset=paper".into(), "iterations=3".into()], "zoo");
        assert_eq!(
            (p.as_str(), rest),
            ("paper", vec!["iterations=3".to_string()])
        );
        assert_eq!(ExpertAlgo::paper_choice("MountainCar-v0"), ExpertAlgo::Dqn);
        assert_eq!(
            ExpertAlgo::paper_choice("sensor-emission"),
            ExpertAlgo::A3cPpo
        );
        assert_eq!(ExpertAlgo::paper_choice("CartPole-v1"), ExpertAlgo::Ppo);
    }
}
