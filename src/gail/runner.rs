//! The outer loop around [`Gail`]: iterations with metrics, periodic evaluation on the true
//! reward, checkpoints, resume, the final 100-episode evaluation, `summary.json` and the
//! learning-curve PNG.

use std::collections::BTreeMap;
use std::time::Instant;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use plotters::style::RGBColor;

use super::config::GailConfig;
use super::discriminator::Pairs;
use super::evaluate::evaluate;
use super::plot::{plot_curves, Series};
use super::qgail::Gail;
use super::run_dir::{
    read_metrics, CheckpointMeta, MetricsRow, MetricsWriter, RunDir, Summary, CURVE,
};
use crate::envs::{Env, VecEnv};
use crate::rng::{stream, Rng};

/// Seed stream indices (kept apart from the initialisation streams in `qgail.rs`).
const EVAL_STREAM: u64 = 2000;
const FINAL_EVAL_STREAM: u64 = 9999;
const RESUME_STREAM: u64 = 3000;
const BC_EVAL_STREAM: u64 = 9998;

/// One environment by id: the task registry, or the quantum sensor directly while the
/// registry does not list it yet.
pub fn make_env(id: &str) -> Result<Box<dyn Env>> {
    if crate::sensor::env::ENV_IDS.contains(&id) {
        return Ok(Box::new(crate::sensor::env::make_env(id)?));
    }
    Ok(crate::tasks::make(id)?)
}

/// `n` copies of environment `id`.
pub fn make_vec_env(id: &str, n: usize) -> Result<VecEnv> {
    Ok(VecEnv::new(
        (0..n).map(|_| make_env(id)).collect::<Result<Vec<_>>>()?,
    )?)
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

fn std(v: &[f64]) -> f64 {
    let m = mean(v);
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

fn rng_state(r: &Rng) -> (Vec<u8>, u64, u128) {
    (r.get_seed().to_vec(), r.get_stream(), r.get_word_pos())
}

fn rng_from(state: &(Vec<u8>, u64, u128)) -> Result<Rng> {
    use rand::SeedableRng;
    let seed: [u8; 32] = state
        .0
        .as_slice()
        .try_into()
        .context("checkpoint RNG seed must be 32 bytes")?;
    let mut r = Rng::from_seed(seed);
    r.set_stream(state.1);
    r.set_word_pos(state.2);
    Ok(r)
}

/// Whether a target counts as reached: the sensor compares QFI, others the return.
fn score(cfg: &GailConfig, ret: f64, qfi: f64) -> f64 {
    if cfg.env.starts_with("sensor") && qfi.is_finite() {
        qfi
    } else {
        ret
    }
}

/// Train `cfg` in `run` (a fresh directory, or one to resume when `resume`), imitating
/// `expert`. Returns the summary it also writes.
pub fn train(
    cfg: &GailConfig,
    expert: Pairs,
    run: &RunDir,
    resume: bool,
    progress: bool,
) -> Result<Summary> {
    if cfg.threads > 0 {
        // Ignore the error when a pool already exists (e.g. in tests).
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(cfg.threads)
            .build_global();
    }
    let envs = make_vec_env(&cfg.env, cfg.num_envs)?;
    let mut gail = Gail::new(cfg.clone(), envs, expert)?;
    // Fresh single environments for evaluation episodes.
    let make = || make_env(&cfg.env);
    let mut meta = CheckpointMeta::default();
    if resume {
        let (map, m) = run.load_checkpoint()?;
        gail.restore(&map).context("restoring the checkpoint")?;
        gail.rng = rng_from(&m.rng)?;
        gail.iteration = m.iteration;
        gail.env_steps = m.env_steps;
        let seed: u64 =
            rand::Rng::random(&mut stream(cfg.seed, RESUME_STREAM + m.iteration as u64));
        gail.reset_envs(seed)?;
        meta = m;
    } else if cfg.bc.epochs > 0 {
        let mut stats = gail
            .behaviour_clone()
            .context("behaviour-cloning warm start")?;
        let ev = evaluate(
            gail.policy.as_ref(),
            &make,
            cfg.final_eval_episodes,
            rand::Rng::random(&mut stream(cfg.seed, BC_EVAL_STREAM)),
            cfg.eval_deterministic,
        )?;
        stats.eval_return = Some(mean(&ev.returns));
        stats.eval_qfi = ev.mean_qfi();
        meta.bc = Some(stats);
    }
    let start_iteration = gail.iteration;
    let mut metrics =
        MetricsWriter::open(run, &gail.group_names(), resume.then_some(start_iteration))?;
    let clock = Instant::now();
    let wall0 = meta.wall_s;
    let bar = if progress {
        ProgressBar::new(cfg.iterations as u64)
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} it  {msg}  ETA {eta}")
            .expect("static template")
            .progress_chars("=> "),
    );
    bar.set_prefix(format!("{} {}", cfg.env, cfg.algo));
    bar.set_position(start_iteration as u64);
    let mut last_eval = f64::NAN;
    for it in start_iteration..cfg.iterations {
        if cfg.ppo.anneal_lr {
            gail.set_lr_fraction(1.0 - it as f64 / cfg.iterations as f64);
        }
        let t_collect = Instant::now();
        let batch = gail.collect()?;
        let collect_s = t_collect.elapsed().as_secs_f64();
        let t_disc = Instant::now();
        let d = gail.update_discriminator(&batch)?;
        let (mut rewards, abs) = gail.expert_rewards(&batch)?;
        if cfg.ppo.norm_reward {
            let r64: Vec<f64> = rewards.iter().map(|&r| r as f64).collect();
            let s = std(&r64).max(1e-8) as f32;
            rewards.iter_mut().for_each(|r| *r /= s);
        }
        let disc_s = t_disc.elapsed().as_secs_f64();
        let t_update = Instant::now();
        let (adv, ret) = gail.advantages(&batch, &rewards, abs);
        let train_policy = it >= cfg.bc.hold_iterations;
        let ppo = gail.ppo_update(&batch, &adv, &ret, train_policy)?;
        let update_s = t_update.elapsed().as_secs_f64();
        gail.iteration = it + 1;
        let mut row = MetricsRow {
            iteration: it + 1,
            env_steps: gail.env_steps,
            wall_s: wall0 + clock.elapsed().as_secs_f64(),
            eval_return: f64::NAN,
            train_return: mean(&batch.episode_returns),
            qfi: mean(&batch.episode_qfis),
            disc_loss: d.loss,
            d_expert: d.d_expert,
            d_policy: d.d_policy,
            expert_reward: rewards.iter().map(|&r| r as f64).sum::<f64>()
                / rewards.len().max(1) as f64,
            policy_loss: ppo.policy_loss,
            value_loss: ppo.value_loss,
            entropy: ppo.entropy,
            approx_kl: ppo.approx_kl,
            clip_fraction: ppo.clip_fraction,
            collect_s,
            disc_s,
            update_s,
            eval_s: 0.0,
        };
        let mut norms = ppo.grad_norms.clone();
        norms.insert("disc".into(), d.grad_norm);
        let last = it + 1 == cfg.iterations;
        let mut reached = false;
        if cfg.eval_every > 0 && ((it + 1) % cfg.eval_every == 0 || last) {
            let t_eval = Instant::now();
            let ev = evaluate(
                gail.policy.as_ref(),
                &make,
                cfg.eval_episodes,
                rand::Rng::random(&mut stream(cfg.seed, EVAL_STREAM + it as u64)),
                cfg.eval_deterministic,
            )?;
            row.eval_return = mean(&ev.returns);
            let qfi = ev.mean_qfi().unwrap_or(f64::NAN);
            if qfi.is_finite() {
                row.qfi = qfi;
            }
            last_eval = score(cfg, row.eval_return, qfi);
            row.eval_s = t_eval.elapsed().as_secs_f64();
            if last_eval >= cfg.target && meta.seconds_to_target.is_none() {
                meta.seconds_to_target = Some(wall0 + clock.elapsed().as_secs_f64());
                meta.steps_to_target = Some(gail.env_steps);
                meta.iteration_to_target = Some(it + 1);
                reached = true;
            }
        }
        row.wall_s = wall0 + clock.elapsed().as_secs_f64();
        metrics.write(&row, &norms)?;
        bar.set_message(format!(
            "eval {:.1}  train {:.1}  D(e) {:.2} D(π) {:.2}",
            last_eval, row.train_return, d.d_expert, d.d_policy
        ));
        bar.inc(1);
        let stop = reached && cfg.stop_at_target;
        if last || stop || (cfg.checkpoint_every > 0 && (it + 1) % cfg.checkpoint_every == 0) {
            meta.iteration = it + 1;
            meta.env_steps = gail.env_steps;
            meta.wall_s = row.wall_s;
            meta.rng = rng_state(&gail.rng);
            run.save_checkpoint(gail.checkpoint_tensors()?, &meta)?;
        }
        if stop {
            break;
        }
    }
    bar.finish_and_clear();
    let wall_seconds = wall0 + clock.elapsed().as_secs_f64();
    let summary = final_summary(cfg, &gail, run, &meta, wall_seconds)?;
    Ok(summary)
}

fn final_summary(
    cfg: &GailConfig,
    gail: &Gail,
    run: &RunDir,
    meta: &CheckpointMeta,
    wall_seconds: f64,
) -> Result<Summary> {
    let make = || make_env(&cfg.env);
    let seed: u64 = rand::Rng::random(&mut stream(cfg.seed, FINAL_EVAL_STREAM));
    let ev = evaluate(
        gail.policy.as_ref(),
        &make,
        cfg.final_eval_episodes,
        seed,
        cfg.eval_deterministic,
    )?;
    let r = &ev.returns;
    let counts: BTreeMap<String, usize> = gail.param_counts();
    let policy_params = gail.policy.num_params();
    let summary = Summary {
        env: cfg.env.clone(),
        algo: cfg.algo.clone(),
        seed: cfg.seed,
        policy: format!("{:?}", cfg.policy.kind).to_lowercase(),
        mean_return: mean(r),
        std_return: std(r),
        eval_episodes: r.len(),
        final_qfi: ev.mean_qfi(),
        param_counts: counts,
        policy_params,
        iterations: gail.iteration,
        env_steps: gail.env_steps,
        wall_seconds,
        target: cfg.target,
        seconds_to_target: meta.seconds_to_target,
        steps_to_target: meta.steps_to_target,
        iteration_to_target: meta.iteration_to_target,
        bc: meta.bc.clone(),
    };
    run.write_summary(&summary)?;
    write_curve(cfg, run)?;
    Ok(summary)
}

/// Draw `learning_curve.png` from the run's `metrics.csv`.
pub fn write_curve(cfg: &GailConfig, run: &RunDir) -> Result<()> {
    let (names, rows) = read_metrics(run)?;
    let col = |n: &str| names.iter().position(|x| x == n);
    let (Some(xs), Some(ev), Some(tr), Some(qf)) = (
        col("env_steps"),
        col("eval_return"),
        col("train_return"),
        col("qfi"),
    ) else {
        anyhow::bail!("metrics.csv lacks the expected columns");
    };
    let sensor = cfg.env.starts_with("sensor");
    let pick = |c: usize| rows.iter().map(|r| (r[xs], r[c])).collect::<Vec<_>>();
    let series = if sensor {
        vec![Series {
            name: "QFI (training episodes / evaluation)",
            color: RGBColor(31, 119, 180),
            points: pick(qf),
        }]
    } else {
        vec![
            Series {
                name: "evaluation return",
                color: RGBColor(31, 119, 180),
                points: pick(ev),
            },
            Series {
                name: "training episodes' return",
                color: RGBColor(255, 127, 14),
                points: pick(tr),
            },
        ]
    };
    let title = format!(
        "{} — {} ({:?} policy), seed {}",
        cfg.env, cfg.algo, cfg.policy.kind, cfg.seed
    );
    plot_curves(
        &run.file(CURVE),
        &title,
        "environment steps",
        if sensor { "QFI" } else { "true return" },
        &series,
        Some(cfg.target),
    )
}
