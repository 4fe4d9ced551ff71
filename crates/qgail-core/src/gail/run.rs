//! A training run around [`Gail::iteration`]: the hooks Algorithm 1 itself knows nothing of
//! — periodic evaluation on the true reward, `metrics.csv`, checkpoints and exact resume,
//! the final evaluation and `summary.json` (the learning-curve PNG is the binary's, drawn
//! from `metrics.csv`).

use std::collections::BTreeMap;
use std::time::Instant;

use anyhow::{Context, Result};
use rand::Rng as _;

use super::algorithm::{streams, Gail, IterationStats};
use super::build::build_policy;
use super::config::GailConfig;
use super::pairs::Pairs;
use super::run_dir::events::EventWriter;
use super::run_dir::grad_steps::GradStepsWriter;
use super::run_dir::{CheckpointMeta, MetricsRow, MetricsWriter, PolicyEval, RunDir, Summary};
use super::select::{improves, ExpertProbe, SelectedMeta};
use super::state::{load_policy, ResumeState};
use super::stop::{Interrupted, StopFlag, StopKind};
use crate::envs::{Env, EnvError};
use crate::policy::Policy;
use crate::rl::episodes::{
    mean_final_qfi, mean_return, run_episodes, std_return, Episode, EpisodeOptions,
};
use crate::rng::stream;

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// The figure of merit of an evaluation: the sensor's final QFI, the return otherwise.
fn score(cfg: &GailConfig, episodes: &[Episode]) -> f64 {
    match mean_final_qfi(episodes) {
        Some(q) if cfg.is_sensor() => q,
        _ => mean_return(episodes),
    }
}

/// `episodes` evaluation episodes of `policy` on `cfg`'s task, seeded from stream `index` of
/// the run's seed (disjoint from every training stream; [`streams::FINAL_EVAL`] is the
/// summary's).
pub fn evaluate_policy(
    cfg: &GailConfig,
    policy: &dyn Policy,
    episodes: usize,
    index: u64,
) -> Result<Vec<Episode>> {
    run_evaluation(cfg, policy, episodes, index, false)
}

/// `episodes` episodes of `policy` on `cfg.env` from `seed` (recording nothing), made as a
/// run's own evaluations are: how a front end repeats or extends one.
pub fn evaluate_seeded(
    cfg: &GailConfig,
    policy: &dyn Policy,
    episodes: usize,
    seed: u64,
    deterministic: bool,
) -> Result<Vec<Episode>> {
    let opts = EpisodeOptions {
        episodes,
        seed,
        deterministic,
        record: false,
    };
    task_episodes(cfg, policy, &opts)
}

/// [`evaluate_policy`], keeping the episodes' observations and actions when `record`.
fn run_evaluation(
    cfg: &GailConfig,
    policy: &dyn Policy,
    episodes: usize,
    index: u64,
    record: bool,
) -> Result<Vec<Episode>> {
    let opts = EpisodeOptions {
        episodes,
        seed: stream(cfg.seed, index).random(),
        deterministic: cfg.eval_deterministic,
        record,
    };
    task_episodes(cfg, policy, &opts)
}

/// [`run_episodes`] on fresh copies of `cfg.env`.
fn task_episodes(
    cfg: &GailConfig,
    policy: &dyn Policy,
    opts: &EpisodeOptions,
) -> Result<Vec<Episode>> {
    let make = || crate::tasks::make(&cfg.env);
    let make: &dyn Fn() -> Result<Box<dyn Env>, EnvError> = &make;
    Ok(crate::policy::evaluating(policy, || {
        run_episodes(make, policy, opts)
    })?)
}

fn evaluate(gail: &Gail, episodes: usize, index: u64) -> Result<Vec<Episode>> {
    evaluate_policy(&gail.cfg, gail.policy.as_ref(), episodes, index)
}

/// Column values of the gradient norms: `<group>` (mean over the iteration's steps) and
/// `<group>_max`, for every policy group, `value` and `disc`.
fn norm_columns(stats: &IterationStats) -> BTreeMap<String, f64> {
    let mut norms = BTreeMap::new();
    for g in &stats.ppo.grad_norms {
        norms.insert(g.name.clone(), g.mean);
        norms.insert(format!("{}_max", g.name), g.max);
    }
    norms.insert("disc".into(), stats.disc.grad_norm);
    norms.insert("disc_max".into(), stats.disc.grad_norm_max);
    norms
}

/// What a front end attaches to a run besides its config.
pub struct Hooks<'a> {
    /// Sees every iteration's metrics row (a progress bar, say).
    pub on_row: &'a mut dyn FnMut(&MetricsRow),
    /// Looked at after every iteration ([`super::stop`]).
    pub stop: &'a StopFlag,
    /// Also write every row as TensorBoard scalars into this directory
    /// ([`super::run_dir::events`]).
    pub tensorboard: Option<&'a std::path::Path>,
    /// A new run's starting weights (policy, value network, discriminator; see
    /// [`Gail::load_weights`]); ignored when resuming.
    pub init: Option<&'a crate::nn::Checkpoint>,
}

/// Train `cfg` in `run` (a fresh directory, or one to resume when `resume`), imitating
/// `expert`, with the front end's `hooks`. Returns the summary it also writes. Runs on the
/// current rayon pool; [`super::launch`] gives each run a pool of its config's `threads`.
pub fn train(
    cfg: &GailConfig,
    expert: Pairs,
    run: &RunDir,
    resume: bool,
    hooks: Hooks<'_>,
) -> Result<Summary> {
    let Hooks {
        on_row,
        stop,
        tensorboard,
        init,
    } = hooks;
    let mut events = tensorboard.map(EventWriter::create).transpose()?;
    let probe = ExpertProbe::new(&expert, &crate::tasks::task(&cfg.env)?.action_space())?;
    let mut gail = Gail::new(cfg.clone(), expert)?;
    let mut meta = CheckpointMeta::default();
    if resume {
        let (ckpt, m) = run.load_checkpoint()?;
        let state: ResumeState = serde_json::from_value(m.state.clone()).with_context(|| {
            format!(
                "{}: the checkpoint holds no resumable state (written by an older qgail?)",
                run.path.display()
            )
        })?;
        gail.restore(&ckpt, &state)
            .context("restoring the checkpoint")?;
        meta = m;
    } else if let Some(ckpt) = init {
        gail.load_weights(ckpt)
            .context("loading the starting weights")?;
    } else if cfg.bc.epochs > 0 {
        let mut stats = gail
            .behaviour_clone()
            .context("behaviour-cloning warm start")?;
        let ev = evaluate(&gail, cfg.final_eval_episodes, streams::BC_EVAL)?;
        stats.eval_return = Some(mean_return(&ev));
        stats.eval_qfi = mean_final_qfi(&ev);
        meta.bc = Some(stats);
    }
    let mut groups: Vec<String> = Vec::new();
    for g in gail.group_names() {
        groups.push(format!("{g}_max"));
        groups.insert(groups.len() - 1, g);
    }
    let ledger = gail.policy.ledger();
    let extra: &[&str] = if ledger.is_some() {
        &super::resources::QUANTUM_COLUMNS
    } else {
        &[]
    };
    let mut metrics =
        MetricsWriter::open_with(run, &groups, extra, resume.then_some(gail.iteration))?;
    let mut steps = if cfg.log_grad_steps {
        let names = gail.optimizer.names();
        Some(GradStepsWriter::open(
            run,
            &names,
            resume.then_some(gail.iteration),
        )?)
    } else {
        None
    };
    let clock = Instant::now();
    let wall0 = meta.wall_s;
    let mut budget_hit = false;
    while gail.iteration < cfg.iterations {
        let stats = gail.iteration()?;
        let it = gail.iteration;
        let mut row = MetricsRow {
            iteration: it,
            env_steps: gail.env_steps(),
            eval_return: f64::NAN,
            train_return: mean(&stats.episode_returns),
            qfi: mean(&stats.episode_qfis),
            disc_loss: stats.disc.loss,
            d_expert: stats.disc.d_expert,
            d_policy: stats.disc.d_policy,
            expert_reward: stats.expert_reward,
            policy_loss: stats.ppo.policy_loss,
            value_loss: stats.ppo.value_loss,
            entropy: stats.ppo.entropy,
            approx_kl: stats.ppo.approx_kl,
            clip_fraction: stats.ppo.clip_fraction,
            collect_s: stats.collect_s,
            disc_s: stats.disc_s,
            update_s: stats.update_s,
            expert_nll: f64::NAN,
            expert_mode_err: f64::NAN,
            expert_state_dist: f64::NAN,
            ..Default::default()
        };
        let last = it == cfg.iterations;
        let mut reached = false;
        if cfg.eval_every > 0 && (it % cfg.eval_every == 0 || last) {
            let t = Instant::now();
            // Recorded: model selection compares the visited states with the expert's.
            let ev = run_evaluation(
                cfg,
                gail.policy.as_ref(),
                cfg.eval_episodes,
                streams::EVAL + it as u64 - 1,
                true,
            )?;
            row.eval_return = mean_return(&ev);
            if let Some(q) = mean_final_qfi(&ev) {
                row.qfi = q;
            }
            // Model selection looks at the expert data and the states the evaluation
            // visited, never at its rewards.
            let fit = crate::policy::evaluating(gail.policy.as_ref(), || {
                probe.fit(gail.policy.as_ref(), &ev)
            })?;
            row.expert_nll = fit.nll;
            row.expert_mode_err = fit.mode_err;
            row.expert_state_dist = fit.state_dist;
            let candidate = it as f64 > cfg.select_from * cfg.iterations as f64;
            if candidate && improves(&fit, meta.selected.as_ref(), cfg.select) {
                let sel = SelectedMeta {
                    iteration: it,
                    expert_nll: fit.nll,
                    expert_mode_err: fit.mode_err,
                    expert_state_dist: fit.state_dist,
                };
                run.save_selected(gail.checkpoint_tensors()?, &sel)?;
                meta.selected = Some(sel);
            }
            row.eval_s = t.elapsed().as_secs_f64();
            // Time to target is only measured: the run goes on unless `stop_at_target`.
            if score(cfg, &ev) >= cfg.target && meta.seconds_to_target.is_none() {
                meta.seconds_to_target = Some(wall0 + clock.elapsed().as_secs_f64());
                meta.steps_to_target = Some(gail.env_steps());
                meta.iteration_to_target = Some(it);
                reached = true;
            }
        }
        row.wall_s = wall0 + clock.elapsed().as_secs_f64();
        let norms = norm_columns(&stats);
        let spent = ledger.as_ref().map(|l| l.spent());
        let cells = spent.as_ref().map(super::resources::cells);
        metrics.write_with(&row, &norms, &cells.unwrap_or_default())?;
        // The device budget: what was spent, never what the policy scores.
        let at_budget = cfg.budget_circuits > 0
            && spent.is_some_and(|s| s.device_circuits() >= cfg.budget_circuits);
        budget_hit = at_budget && !last;
        if let Some(ev) = &mut events {
            ev.write_row(&row, &norms)?;
        }
        if let Some(w) = &mut steps {
            w.write(it, &stats.ppo.grad_norms)?;
        }
        on_row(&row);
        let asked = stop.requested().filter(|_| !last);
        let end = reached && cfg.stop_at_target || at_budget || asked.is_some();
        if last || end || (cfg.checkpoint_every > 0 && it % cfg.checkpoint_every == 0) {
            meta.iteration = it;
            meta.env_steps = gail.env_steps();
            meta.wall_s = row.wall_s;
            meta.state = serde_json::to_value(gail.resume_state()?)?;
            run.save_checkpoint(gail.checkpoint_tensors()?, &meta)?;
        }
        if asked == Some(StopKind::Interrupt) {
            return Err(Interrupted { iteration: it }.into());
        }
        if end {
            break;
        }
    }
    let wall_seconds = wall0 + clock.elapsed().as_secs_f64();
    // An interrupt has returned above, so a stop before the last iteration is an early one.
    let stopped_early = gail.iteration < cfg.iterations && stop.requested().is_some();
    let stops = Stops {
        early: stopped_early,
        budget: budget_hit,
    };
    final_summary(&gail, run, &meta, wall_seconds, stops)
}

/// Why a run ended before its `iterations`.
#[derive(Clone, Copy, Debug, Default)]
struct Stops {
    /// Asked to by its front end.
    early: bool,
    /// At its device budget.
    budget: bool,
}

fn final_summary(
    gail: &Gail,
    run: &RunDir,
    meta: &CheckpointMeta,
    wall_seconds: f64,
    stops: Stops,
) -> Result<Summary> {
    let cfg = &gail.cfg;
    let mut ev = evaluate(gail, cfg.final_eval_episodes, streams::FINAL_EVAL)?;
    let (mut checkpoint, mut last_policy) = ("last".to_string(), None);
    let selected = meta.selected.clone().filter(|_| cfg.select.selects());
    let mut extra_eval = crate::noise::ledger::Spent::default();
    if selected.is_some() {
        let policy = selected_policy(cfg, run)?;
        let sel = evaluate_policy(
            cfg,
            policy.as_ref(),
            cfg.final_eval_episodes,
            streams::FINAL_EVAL,
        )?;
        last_policy = Some(PolicyEval {
            mean_return: mean_return(&ev),
            std_return: std_return(&ev),
            final_qfi: mean_final_qfi(&ev),
        });
        ev = sel;
        checkpoint = "selected".into();
        if let Some(l) = policy.ledger() {
            extra_eval = l.spent();
        }
    }
    let summary = Summary {
        env: cfg.env.clone(),
        algo: cfg.algo.name().into(),
        seed: cfg.seed,
        policy: format!("{:?}", cfg.policy.kind).to_lowercase(),
        mean_return: mean_return(&ev),
        std_return: std_return(&ev),
        eval_episodes: ev.len(),
        final_qfi: mean_final_qfi(&ev),
        param_counts: gail.param_counts(),
        policy_params: gail.policy.num_params(),
        iterations: gail.iteration,
        env_steps: gail.env_steps(),
        wall_seconds,
        target: cfg.target,
        seconds_to_target: meta.seconds_to_target,
        steps_to_target: meta.steps_to_target,
        iteration_to_target: meta.iteration_to_target,
        bc: meta.bc.clone(),
        checkpoint,
        selected,
        last_policy,
        stopped_early: stops.early,
        stopped_at_budget: stops.budget,
        quantum: super::resources::resources(cfg, gail.policy.as_ref(), extra_eval),
        parent: run.read_parent()?,
    };
    run.write_summary(&summary)?;
    Ok(summary)
}

/// The policy of the run's `selected.safetensors`.
pub fn selected_policy(cfg: &GailConfig, run: &RunDir) -> Result<Box<dyn Policy>> {
    let (ckpt, _) = run.load_selected()?;
    let task = crate::tasks::task(&cfg.env)?;
    let mut rng = stream(cfg.seed, streams::POLICY_INIT);
    let policy = build_policy(
        cfg,
        task.observation_space().dim(),
        &task.action_space(),
        &mut rng,
        &candle_core::Device::Cpu,
    )?;
    load_policy(policy.as_ref(), &|k| ckpt.get(k).cloned())
        .with_context(|| format!("{}: loading the selected policy", run.path.display()))?;
    Ok(policy)
}
