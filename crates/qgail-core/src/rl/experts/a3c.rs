//! The parallel-worker "A3C+PPO" expert (the quantum sensor): preset `final-qfi` (the default;
//! trained with the sensor reward option `final_factor=1000` unless `env_set` is given) or
//! `paper` (table D1, eq 33 with C = 10) with `preset=paper`; other `key=value` overrides are
//! [`A3cPpoConfig`] fields (e.g. `iterations=500`, `steps_per_worker=100` for T = 10).

use anyhow::Context;

use super::spec::{
    check_checkpoint_env, metrics_writer, overridden, sibling, split_preset, ExpertSpec, Progress,
    Trained,
};
use crate::policy::MlpPolicy;
use crate::rl::a3c_ppo::{self, A3cPpoConfig};

/// The sensor reward options the expert trains with: the spec's, or `final_factor=1000` for
/// the `final-qfi` preset on a sensor task (see [`A3cPpoConfig::final_qfi`]).
fn train_env_set(env: &str, preset: &str, given: &[String]) -> Vec<String> {
    if given.is_empty() && preset == "final-qfi" && crate::tasks::is_sensor(env) {
        vec!["final_factor=1000".to_string()]
    } else {
        given.to_vec()
    }
}

pub(super) fn train(spec: &ExpertSpec, progress: Progress<'_>) -> anyhow::Result<Trained> {
    if let Some(path) = &spec.from {
        let (policy, meta) = MlpPolicy::load(path)?;
        check_checkpoint_env(&meta, path, &spec.env)?;
        return Ok(Trained::loaded(Box::new(policy)));
    }
    let (preset, sets) = split_preset(&spec.sets, "final-qfi");
    let mut base = A3cPpoConfig::preset(&preset)?;
    base.seed = spec.seed;
    let cfg: A3cPpoConfig = overridden(&base, &sets)?;
    cfg.validate()?;
    let env_set = train_env_set(&spec.env, &preset, &spec.env_set);
    let make = || crate::tasks::make_with(&spec.env, &env_set);
    let mut csv = metrics_writer(&spec.out)?;
    let mut io_err = None;
    let out = a3c_ppo::train(&cfg, &make, |row| {
        if let Err(e) = csv
            .serialize(row)
            .and_then(|_| csv.flush().map_err(csv::Error::from))
        {
            io_err.get_or_insert(e);
        }
        let msg = format!(
            "return {:.2}  final QFI {:.4}  σ {:.3}  {:.0} sps",
            row.episodic_return, row.episodic_final_qfi, row.std_mean, row.steps_per_second
        );
        progress(row.iteration as u64, cfg.iterations as u64, &msg);
    })?;
    if let Some(e) = io_err {
        return Err(e).context("writing metrics");
    }
    let mut meta = std::collections::BTreeMap::new();
    meta.insert("env_id".into(), spec.env.clone());
    meta.insert("algo".into(), "a3c-ppo".into());
    meta.insert("env_set".into(), env_set.join(" "));
    meta.insert("a3c_ppo_preset".into(), preset.clone());
    meta.insert("a3c_ppo_config".into(), serde_json::to_string(&cfg)?);
    out.policy.save(&sibling(&spec.out, "safetensors"), &meta)?;
    let mut extra = serde_json::Map::new();
    extra.insert("a3c_ppo_preset".into(), preset.into());
    extra.insert("train_env_set".into(), env_set.into());
    extra.insert("best_eval_return".into(), out.best_eval_return.into());
    extra.insert("best_eval_final_qfi".into(), out.best_eval_final_qfi.into());
    Ok(Trained {
        policy: Some(Box::new(out.policy)),
        episodes: Vec::new(),
        train_wall_seconds: out.wall_seconds,
        train_env_steps: out.env_steps,
        reached_target: None,
        extra,
    })
}
