//! The PPO expert (CartPole-v1, Acrobot-v1): rl-baselines3-zoo's settings
//! ([`PpoTrainConfig::for_env`]) with `key=value` overrides, or a saved policy.

use std::collections::BTreeMap;

use anyhow::Context;

use super::spec::{
    check_checkpoint_env, env_maker, metrics_writer, overridden, sibling, ExpertSpec, Progress,
    Trained,
};
use crate::policy::MlpPolicy;
use crate::rl::ppo::{train as train_ppo, IterationLog, PpoTrainConfig};

/// One metrics row of the PPO expert.
#[derive(serde::Serialize)]
struct Row<'a> {
    iteration: usize,
    env_steps: u64,
    wall_seconds: f64,
    sps: f64,
    episodic_return: f64,
    episodes: usize,
    learning_rate: f64,
    clip_coef: f64,
    eval_return: f64,
    policy_loss: f64,
    value_loss: f64,
    entropy: f64,
    approx_kl: f64,
    clip_fraction: f64,
    explained_variance: f64,
    grad_norms: &'a str,
}

pub(super) fn train(spec: &ExpertSpec, progress: Progress<'_>) -> anyhow::Result<Trained> {
    if let Some(path) = &spec.from {
        let (policy, meta) = MlpPolicy::load(path)?;
        check_checkpoint_env(&meta, path, &spec.env)?;
        return Ok(Trained::loaded(Box::new(policy)));
    }
    let base = PpoTrainConfig {
        ..PpoTrainConfig::for_env(&spec.env)
    };
    let cfg: PpoTrainConfig = overridden(&base, &spec.sets)?;
    cfg.validate()?;
    let mut csv = metrics_writer(&spec.out)?;
    let iterations = cfg.total_timesteps / (cfg.num_envs * cfg.num_steps) as u64;
    let mut io_err = None;
    let mut on_iter = |l: &IterationLog| {
        let s = &l.stats;
        let norms: Vec<String> = s
            .grad_norms
            .iter()
            .map(|g| format!("{}={:.4}", g.name, g.mean))
            .collect();
        let norms = norms.join(";");
        let row = Row {
            iteration: l.iteration,
            env_steps: l.env_steps,
            wall_seconds: l.wall_seconds,
            sps: l.sps,
            episodic_return: l.episodic_return,
            episodes: l.episodes,
            learning_rate: l.learning_rate,
            clip_coef: l.clip_coef,
            eval_return: l.eval_return,
            policy_loss: s.policy_loss,
            value_loss: s.value_loss,
            entropy: s.entropy,
            approx_kl: s.approx_kl,
            clip_fraction: s.clip_fraction,
            explained_variance: s.explained_variance,
            grad_norms: &norms,
        };
        if let Err(e) = csv
            .serialize(row)
            .and_then(|_| csv.flush().map_err(csv::Error::from))
        {
            io_err.get_or_insert(e);
        }
        let eval = if l.eval_return.is_finite() {
            format!(" eval {:.1}", l.eval_return)
        } else {
            String::new()
        };
        progress(
            l.iteration as u64,
            iterations,
            &format!("return {:.1}{eval}  {:.0} sps", l.episodic_return, l.sps),
        );
    };
    let out = train_ppo(&env_maker(spec), &cfg, spec.seed, &mut on_iter)?;
    if let Some(e) = io_err {
        return Err(e).context("writing metrics");
    }
    let meta = BTreeMap::from([
        ("env_id".to_string(), spec.env.clone()),
        ("algo".to_string(), "ppo".to_string()),
        ("ppo_config".to_string(), serde_json::to_string(&cfg)?),
    ]);
    out.policy.save(&sibling(&spec.out, "safetensors"), &meta)?;
    Ok(Trained {
        policy: Some(Box::new(out.policy)),
        episodes: Vec::new(),
        train_wall_seconds: out.wall_seconds,
        train_env_steps: out.env_steps,
        reached_target: out.reached_target,
        extra: Default::default(),
    })
}
