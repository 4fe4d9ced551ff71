//! The DQN expert (MountainCar-v0): preset `zoo` (rl-baselines3-zoo, the default) or `paper`
//! (table D1) with `preset=paper`; other `key=value` overrides are [`DqnConfig`] fields
//! (e.g. `total_timesteps=200000`, `exploration.end=0.05`).

use anyhow::Context;

use super::spec::{
    check_checkpoint_env, env_maker, metrics_writer, overridden, sibling, split_preset, ExpertSpec,
    Progress, Trained,
};
use crate::rl::dqn::{self, DqnConfig, QNetwork};

pub(super) fn train(spec: &ExpertSpec, progress: Progress<'_>) -> anyhow::Result<Trained> {
    if let Some(path) = &spec.from {
        let ck = crate::nn::load_checkpoint(path, &candle_core::Device::Cpu)?;
        check_checkpoint_env(&ck.metadata, path, &spec.env)?;
        return Ok(Trained::loaded(Box::new(QNetwork::load(path)?)));
    }
    let (preset, sets) = split_preset(&spec.sets, "zoo");
    let mut base = DqnConfig::preset(&preset)?;
    base.seed = spec.seed;
    let cfg: DqnConfig = overridden(&base, &sets)?;
    cfg.validate()?;
    let mut csv = metrics_writer(&spec.out)?;
    let mut io_err = None;
    let total = cfg.total_timesteps as u64;
    let out = dqn::train(&cfg, &env_maker(spec), |row| {
        if let Err(e) = csv
            .serialize(row)
            .and_then(|_| csv.flush().map_err(csv::Error::from))
        {
            io_err.get_or_insert(e);
        }
        let msg = format!(
            "ε {:.3}  eval {:.1}  {:.0} sps",
            row.epsilon, row.eval_return, row.steps_per_second
        );
        progress(row.step as u64, total, &msg);
    })?;
    if let Some(e) = io_err {
        return Err(e).context("writing metrics");
    }
    let target = (spec.env == "MountainCar-v0").then_some(-110.0);
    let reached_target = target.and_then(|t| {
        out.log
            .iter()
            .find(|r| r.eval_return >= t)
            .map(|r| (r.step as u64, r.wall_seconds))
    });
    let mut meta = std::collections::BTreeMap::new();
    meta.insert("env_id".into(), spec.env.clone());
    meta.insert("dqn_config".into(), serde_json::to_string(&cfg)?);
    out.q_net.save(&sibling(&spec.out, "safetensors"), &meta)?;
    let mut extra = serde_json::Map::new();
    extra.insert("dqn_preset".into(), preset.into());
    extra.insert("best_eval_return".into(), out.best_eval_return.into());
    extra.insert("gradient_steps".into(), out.gradient_steps.into());
    Ok(Trained {
        policy: Some(Box::new(out.q_net)),
        episodes: Vec::new(),
        train_wall_seconds: out.wall_seconds,
        train_env_steps: out.env_steps as u64,
        reached_target,
        extra,
    })
}
