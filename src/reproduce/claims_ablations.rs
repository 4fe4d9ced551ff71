//! The paper's claims that one change to Algorithm 1 tests against the task's headline cell
//! ([`super::claim_cells`]): deeper circuits on MountainCar, the gradient clip on the
//! sensor, the amount of expert data, the rate of the variational angles, the observables.
//! Ids and tests are those of `docs/results/claims.md`.

use std::path::Path;

use anyhow::Result;

use super::claim_cells::{
    episodes_name, observables_name, DEEP_LAYERS, EPISODE_PRESETS, FEWER_EPISODES, LR_VAR_LARGE,
    LR_VAR_LARGE_VALUE, NO_CLIP,
};
use super::claims::{claim, interval, steps_to_target, Claim, Level};
use super::claims_stability::{drop_words, drops};
use super::collect::{Results, RunResult};
use super::figures::headline_runs;
use super::main_text::sweep_name;
use super::plan::{load_preset, Job, Presets, CLASSIC, SENSORS};
use super::stats::iqm;
use super::verdict::{all, beats, does_not_beat, no_difference, Better, Row, TOLERANCE};

const F: Row = Row::Faithful;
const UP: Better = Better::Higher;

/// Every row of this file.
pub fn rows(jobs: &[Job], res: &Results, configs: &Presets, out: &Path) -> Result<Vec<Claim>> {
    let mut c = Vec::new();
    for (k, stem) in CLASSIC.iter().enumerate() {
        let preset = format!("{stem}_qgail");
        let cfg = load_preset(configs, &preset)?;
        let level = Level::of_task(&cfg, out)?;
        let (q, _) = headline_runs(jobs, res, configs, stem)?;
        let env = cfg.env.as_str();
        let head = level.of(&q);
        // C145–C147: the observables have no vital impact.
        let obs = observables_name(stem);
        let other = level.of(&res.of(jobs, &preset, obs));
        let delta = TOLERANCE * level.value.abs();
        c.push(claim(
            ["C145", "C146", "C147"][k],
            "E",
            format!("the observables have no vital impact on {env} with a classical post-processing layer (`{obs}` against the headline cell, margin ±{delta})"),
            format!("headline {}; `{obs}` {}", interval(&head, 1), interval(&other, 1)),
            no_difference(&other, &head, delta, F),
        ));
        match *stem {
            "mountaincar" => {
                // C24: a thin circuit can take 5 or 6 layers.
                let cell = |l: usize| {
                    level.of(&res.of(jobs, &preset, &sweep_name(&cfg, &preset, l, true)))
                };
                let (b, best) = (1..=4)
                    .map(|l| (l, cell(l)))
                    .filter(|(_, x)| !x.is_empty())
                    .max_by(|a, b| iqm(&a.1).total_cmp(&iqm(&b.1)))
                    .unwrap_or((1, Vec::new()));
                let (l5, l6) = (cell(5), cell(DEEP_LAYERS));
                c.push(claim(
                    "C24",
                    "5.1",
                    format!("on {env} (2 qubits) the circuit can take up to 5 or 6 layers (the best of L = 1…4, here L = {b}, beats neither L = 5 nor L = {DEEP_LAYERS}; λ trained)"),
                    format!("L = {b} {}, L = 5 {}, L = {DEEP_LAYERS} {}", interval(&best, 1), interval(&l5, 1), interval(&l6, 1)),
                    all(&[does_not_beat(&best, &l5, UP, F), does_not_beat(&best, &l6, UP, F)]),
                ));
            }
            "acrobot" => {
                // C141: a smaller rate for the quantum parameters.
                let large = level.of(&res.of(jobs, &preset, LR_VAR_LARGE));
                c.push(claim(
                    "C141",
                    "D",
                    format!("the variational angles want a smaller rate on {env}: `lr_var` {} (the preset's) beats {LR_VAR_LARGE_VALUE}", cfg.policy.lr_var),
                    format!("{} {}; {LR_VAR_LARGE_VALUE} {}", cfg.policy.lr_var, interval(&head, 1), interval(&large, 1)),
                    beats(&head, &large, UP, F),
                ));
            }
            _ => {}
        }
        if EPISODE_PRESETS.contains(&preset.as_str()) {
            c.extend(episodes(jobs, res, &cfg, &preset, &level, &q));
        }
    }
    for (k, stem) in SENSORS.iter().enumerate() {
        let preset = format!("{stem}_qgail");
        let cfg = load_preset(configs, &preset)?;
        let level = Level::of_task(&cfg, out)?;
        let (q, _) = headline_runs(jobs, res, configs, stem)?;
        let env = cfg.env.as_str();
        // C66–C67: the clip avoids gradient anomalies (fewer return drops with it).
        let free = res.of(jobs, &preset, NO_CLIP);
        let (dq, df) = (drops(&q), drops(&free));
        c.push(claim(
            ["C66", "C67"][k],
            "5.2",
            format!("the gradient clip avoids gradient anomalies on {env}: without it (`policy.clip_value=0`) runs have more return drops than with the paper's clip {}", cfg.policy.clip_value),
            format!("{}: clip {}, none {}; final QFI / GRAPE: clip {}, none {}", drop_words(), interval(&dq, 1), interval(&df, 1), interval(&level.of(&q), 4), interval(&level.of(&free), 4)),
            beats(&df, &dq, UP, F),
        ));
        if EPISODE_PRESETS.contains(&preset.as_str()) {
            c.extend(episodes(jobs, res, &cfg, &preset, &level, &q));
        }
    }
    Ok(c)
}

/// C89, C102, C103 on one preset: behaviour cloning alone and QGAIL on 10, 30 and 100 expert
/// episodes (`q`, the headline runs, have the preset's 100).
fn episodes(
    jobs: &[Job],
    res: &Results,
    cfg: &qgail_core::gail::config::GailConfig,
    preset: &str,
    level: &Level,
    q: &[&RunResult],
) -> Vec<Claim> {
    let env = cfg.env.as_str();
    let n = cfg.expert_episodes;
    let sizes: Vec<usize> = FEWER_EPISODES.iter().copied().chain([n]).collect();
    // The cells by size, smallest first: BC alone, QGAIL.
    let bc: Vec<Vec<&RunResult>> = sizes
        .iter()
        .map(|&e| {
            let name = if e == n {
                "bc-only".to_string()
            } else {
                episodes_name(e, true)
            };
            res.of(jobs, preset, &name)
        })
        .collect();
    let qg: Vec<Vec<&RunResult>> = sizes
        .iter()
        .map(|&e| {
            if e == n {
                q.to_vec()
            } else {
                res.of(jobs, preset, &episodes_name(e, false))
            }
        })
        .collect();
    let rises = |cells: &[Vec<f64>], way: Better| -> super::verdict::Verdict {
        all(&cells
            .windows(2)
            .map(|w| beats(&w[1], &w[0], way, F))
            .collect::<Vec<_>>())
    };
    let by_size = |cells: &[Vec<f64>], digits: usize| -> String {
        sizes
            .iter()
            .zip(cells)
            .map(|(e, x)| format!("{e} episodes {}", interval(x, digits)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let d = level.digits;
    let bc_scores: Vec<Vec<f64>> = bc.iter().map(|r| level.of(r)).collect();
    let q_scores: Vec<Vec<f64>> = qg.iter().map(|r| level.of(r)).collect();
    let q_steps: Vec<Vec<f64>> = qg.iter().map(|r| steps_to_target(r).0).collect();
    vec![
        claim(
            "C89",
            "A.3",
            format!("behaviour cloning needs much data on {env}: its score rises from 10 to 30 to {n} expert episodes"),
            by_size(&bc_scores, d),
            rises(&bc_scores, UP),
        ),
        claim(
            "C102",
            "C",
            format!("more expert trajectories give better returns on {env}: QGAIL's score rises from 10 to 30 to {n} expert episodes"),
            by_size(&q_scores, d),
            rises(&q_scores, UP),
        ),
        claim(
            "C103",
            "C",
            format!("more expert trajectories cost more training on {env}: QGAIL's steps to the target rise with the episodes (an unreached run counts as its budget)"),
            by_size(&q_steps, 0),
            rises(&q_steps, UP),
        ),
    ]
}
