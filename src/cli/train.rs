//! `qgail train` (QGAIL or classical GAIL from a preset) and `qgail eval` (a run's checkpoint).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;

use crate::gail::config::GailConfig;
use crate::gail::evaluate::evaluate;
use crate::gail::expert::{ensure_expert, load_expert};
use crate::gail::policies::build_policy;
use crate::gail::qgail::load_policy;
use crate::gail::run_dir::RunDir;
use crate::gail::runner::{make_env, train};

/// Train QGAIL or classical GAIL.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Preset TOML (see `configs/`; every key is documented in `src/gail/config.rs`).
    #[arg(long, default_value = "configs/cartpole_qgail.toml")]
    pub config: PathBuf,
    /// Seed (overrides the preset's `seed`).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override a preset key, e.g. `--set ppo.epochs=10 --set policy.layers=3`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Parent directory of run directories.
    #[arg(long, default_value = "runs")]
    pub out_dir: PathBuf,
    /// Continue the run in this directory from its last checkpoint (its config is reused).
    #[arg(long, value_name = "RUN_DIR")]
    pub resume: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Evaluate a trained run's checkpoint on the true reward.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Run directory (holds `config.toml` and `checkpoint.safetensors`).
    #[arg(long = "run", value_name = "DIR")]
    pub run: PathBuf,
    /// Evaluation episodes.
    #[arg(long, default_value_t = 100)]
    pub episodes: usize,
    /// Seed of the evaluation episodes.
    #[arg(long, default_value_t = 12345)]
    pub seed: u64,
    /// Sample actions instead of taking the most likely one.
    #[arg(long)]
    pub stochastic: bool,
    /// Continuous-control tasks (the sensor): also write the actions of the first evaluation
    /// episode to this CSV, one row per step, a column per control.
    /// `qgail sensor qfi --controls FILE` reads it back, e.g. to compare with GRAPE.
    #[arg(long, value_name = "CSV")]
    pub controls: Option<PathBuf>,
}

pub fn run(args: TrainArgs) -> Result<()> {
    // Config first, then the expert, and only then a new run directory, so a bad config or
    // expert leaves nothing behind.
    let (cfg, existing) = match &args.resume {
        Some(dir) => {
            if !args.sets.is_empty() || args.seed.is_some() {
                bail!("--resume continues a run with its saved config; --set and --seed are not allowed with it");
            }
            let run = RunDir::open(dir)?;
            if !run.has_checkpoint() {
                bail!(
                    "{} has no checkpoint yet; start a new run instead",
                    dir.display()
                );
            }
            (run.read_config()?, Some(run))
        }
        None => {
            let mut cfg = GailConfig::load(&args.config.to_string_lossy(), &args.sets)?;
            if let Some(seed) = args.seed {
                cfg.seed = seed;
            }
            (cfg, None)
        }
    };
    ensure_expert(&cfg, args.quiet)?;
    let probe = make_env(&cfg.env)?;
    let expert = load_expert(
        Path::new(&cfg.expert),
        &cfg.env,
        probe.observation_space().dim(),
        &probe.action_space(),
        cfg.expert_episodes,
        cfg.disc.absorbing,
    )?;
    let resume = existing.is_some();
    let run = match existing {
        Some(run) => run,
        None => {
            let run = RunDir::create(&args.out_dir, &cfg.env, &cfg.algo, cfg.seed)?;
            run.write_config(&cfg)?;
            run
        }
    };
    if !args.quiet {
        eprintln!(
            "{}: imitating {} expert episodes (mean return {:.1}) from {}; run directory {}",
            cfg.env,
            expert.episodes,
            expert.mean_return,
            cfg.expert,
            run.path.display()
        );
    }
    let s = train(&cfg, expert.pairs, &run, resume, !args.quiet)?;
    let to_target = match (s.seconds_to_target, s.steps_to_target) {
        (Some(t), Some(n)) => format!("target {} reached after {t:.1} s, {n} steps", s.target),
        _ => format!("target {} not reached", s.target),
    };
    let qfi = s
        .final_qfi
        .map(|q| format!(", final QFI {q:.4}"))
        .unwrap_or_default();
    println!(
        "{} {} seed {}: mean return {:.2} ± {:.2} over {} episodes{qfi}; {to_target}; {} iterations, {} steps, {:.1} s; {}",
        s.env,
        s.algo,
        s.seed,
        s.mean_return,
        s.std_return,
        s.eval_episodes,
        s.iterations,
        s.env_steps,
        s.wall_seconds,
        run.path.display()
    );
    Ok(())
}

pub fn eval(args: EvalArgs) -> Result<()> {
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let run = RunDir::open(&args.run)?;
    let cfg = run.read_config()?;
    let (map, meta) = run.load_checkpoint()?;
    let probe = make_env(&cfg.env)?;
    let mut rng = crate::rng::stream(cfg.seed, 1001);
    let policy = build_policy(
        &cfg,
        probe.observation_space().dim(),
        &probe.action_space(),
        &mut rng,
        &candle_core::Device::Cpu,
    )?;
    load_policy(policy.as_ref(), &|k| map.get(k).cloned())
        .context("loading the policy from the checkpoint")?;
    let make = || make_env(&cfg.env);
    let ev = evaluate(
        policy.as_ref(),
        &make,
        args.episodes,
        args.seed,
        !args.stochastic,
    )?;
    if let Some(path) = &args.controls {
        write_controls(&ev.first_episode_actions, &cfg.env, path)?;
    }
    let r = &ev.returns;
    let mean = r.iter().sum::<f64>() / r.len() as f64;
    let std = (r.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / r.len() as f64).sqrt();
    let qfi = match ev.mean_qfi() {
        Some(q) => format!(", mean final QFI {q:.4}"),
        None => String::new(),
    };
    println!(
        "{} {} (checkpoint at iteration {}): mean return {mean:.2} ± {std:.2} over {} episodes{qfi}",
        cfg.env, cfg.algo, meta.iteration, args.episodes
    );
    Ok(())
}

/// The evaluation's first episode's continuous actions as a controls CSV (`u0,u1,…` header,
/// one row per step, written by [`crate::sensor::controls::write_controls`]), so
/// `qgail sensor qfi --controls` replays exactly the evaluated episode.
fn write_controls(actions: &[crate::envs::Action], env_id: &str, path: &Path) -> Result<()> {
    use crate::envs::{Action, Space};
    let Space::Box { low, .. } = make_env(env_id)?.action_space() else {
        bail!("--controls needs a continuous-action task, but {env_id} has discrete actions");
    };
    let header: Vec<String> = (0..low.len()).map(|i| format!("u{i}")).collect();
    let names: Vec<&str> = header.iter().map(String::as_str).collect();
    let rows: Vec<Vec<f64>> = actions
        .iter()
        .filter_map(|a| match a {
            Action::Continuous(v) => Some(v.clone()),
            Action::Discrete(_) => None,
        })
        .collect();
    crate::sensor::controls::write_controls(path, &names, &rows)
        .with_context(|| format!("writing {}", path.display()))?;
    eprintln!("controls of one episode -> {}", path.display());
    Ok(())
}
