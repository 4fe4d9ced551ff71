//! The GRAPE expert for the quantum sensor: optimise the controls with GRAPE (seeded
//! restarts), then record episodes that apply them step by step. The sensor is
//! deterministic, so every episode is the same trajectory; its final QFI is the GRAPE optimum.
//! On a multi-parameter task (`-mp` ids) GRAPE minimises `Tr(W F⁻¹)` instead
//! ([`crate::sensor::mp::grape_mp`]) and the episodes' QFI is `1/Tr(W F⁻¹)`.

use std::time::Instant;

use anyhow::bail;

use super::spec::{ExpertSpec, Trained};
use crate::envs::Action;
use crate::rl::episodes::Episode;

pub(super) fn train(spec: &ExpertSpec) -> anyhow::Result<Trained> {
    if !crate::tasks::is_sensor(&spec.env) {
        bail!(crate::failure::BadInput(format!(
            "--algo grape is for the quantum sensor ({}), not `{}`",
            crate::tasks::SENSOR_IDS.join(", "),
            spec.env
        )));
    }
    if spec.from.is_some() {
        bail!(crate::failure::BadInput::new(
            "--algo grape has no checkpoint to load; drop --from"
        ));
    }
    let env = crate::sensor::make_env(&spec.env)?;
    let opts = crate::sensor::GrapeOptions {
        seed: spec.seed,
        ..Default::default()
    };
    let t0 = Instant::now();
    let mut extra = serde_json::Map::new();
    let controls = match env.mp() {
        None => {
            let result = crate::sensor::grape(env.sensor(), &opts)?;
            extra.insert("grape_qfi".into(), result.qfi.into());
            extra.insert("no_control_qfi".into(), result.no_control_qfi.into());
            extra.insert("noiseless_limit".into(), result.noiseless_limit.into());
            result.controls
        }
        Some(mp) => {
            let result = crate::sensor::mp::grape_mp(mp, &opts, &|_| {})?;
            extra.insert("grape_bound".into(), result.bound.into());
            extra.insert("grape_qfi".into(), (1.0 / result.bound).into());
            extra.insert("no_control_bound".into(), result.no_control_bound.into());
            result.controls
        }
    };
    let wall = t0.elapsed().as_secs_f64();
    let mut episodes = Vec::with_capacity(spec.episodes);
    for _ in 0..spec.episodes {
        let mut env = crate::tasks::make_with(&spec.env, &spec.env_set)?;
        let mut obs = env.reset(Some(spec.seed))?;
        let mut ep = Episode::default();
        for u in &controls {
            let action = Action::Continuous(u.clone());
            let step = env.step(&action)?;
            ep.observations
                .push(std::mem::replace(&mut obs, step.observation));
            ep.actions.push(action);
            ep.rewards.push(step.reward);
            ep.qfi.extend(step.info.qfi);
            ep.terminated = step.terminated;
        }
        episodes.push(ep);
    }
    Ok(Trained {
        policy: None,
        episodes,
        train_wall_seconds: wall,
        train_env_steps: 0,
        reached_target: None,
        extra,
    })
}
