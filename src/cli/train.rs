//! `qgail train` (QGAIL or classical GAIL from a preset) and `qgail eval` (a run's checkpoint).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;

use super::progress::{bar, reporter};
use crate::envs::{Action, Space};
use crate::gail::algorithm::streams;
use crate::gail::expert::{expert_algo, expert_path};
use crate::gail::run::train;
use crate::gail::run_dir::RunDir;
use crate::gail::trained::{pin_expert, TrainedRun};
use crate::rl::episodes::{mean_final_qfi, mean_return, run_episodes, std_return, EpisodeOptions};

/// Train QGAIL or classical GAIL.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// A built-in preset's name (`qgail presets` lists them) or a TOML file (a path with a
    /// `/` or the `.toml` extension; every key is documented in `src/gail/config/`).
    #[arg(long, value_name = "NAME|FILE", default_value = crate::presets::DEFAULT)]
    pub config: String,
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
    /// Where the presets' experts are recorded and reused (default: `$QGAIL_EXPERTS`, else
    /// the user data directory's `qgail/experts`, e.g. `~/.local/share/qgail/experts`).
    #[arg(long, value_name = "DIR")]
    pub experts_dir: Option<PathBuf>,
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
    /// Evaluation episodes (default: the run's `final_eval_episodes`).
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Seed of the evaluation episodes (default: the run's own final-evaluation seed, so
    /// `qgail eval --run DIR` reproduces `summary.json` exactly).
    #[arg(long)]
    pub seed: Option<u64>,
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
    let (mut cfg, existing) = match &args.resume {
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
            let mut cfg = super::presets::load_config(&args.config, &args.sets)?;
            if let Some(seed) = args.seed {
                cfg.seed = seed;
            }
            (cfg, None)
        }
    };
    if existing.is_none() {
        crate::rl::experts::check_output(&args.out_dir.join("probe"))
            .with_context(|| format!("--out-dir {}", args.out_dir.display()))?;
    }
    let expert = {
        let dir = args.experts_dir.as_deref();
        let path = expert_path(&cfg, dir)?;
        if !args.quiet && !path.is_file() && cfg.expert_checksum.is_empty() {
            eprintln!(
                "{}: recording the {} expert (seed {}) into {}",
                cfg.env,
                expert_algo(&cfg).name(),
                cfg.expert_seed,
                path.display()
            );
        }
        let bar = bar(args.quiet, 0, "it", &format!("expert for {}", cfg.env));
        let (e, _) = pin_expert(&mut cfg, dir, &mut reporter(&bar))?;
        bar.finish_and_clear();
        e
    };
    let resume = existing.is_some();
    let run = match existing {
        Some(run) => run,
        None => {
            let run = RunDir::create(&args.out_dir, &cfg.env, cfg.algo.name(), cfg.seed)?;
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
    let bar = bar(
        args.quiet,
        cfg.iterations as u64,
        "it",
        &format!("{} {}", cfg.env, cfg.algo.name()),
    );
    let mut on_row = |r: &crate::gail::run_dir::MetricsRow| {
        bar.set_position(r.iteration as u64);
        bar.set_message(format!(
            "eval {:.1}  train {:.1}  D(e) {:.2} D(π) {:.2}",
            r.eval_return, r.train_return, r.d_expert, r.d_policy
        ));
    };
    let s = train(&cfg, expert.pairs, &run, resume, &mut on_row)?;
    bar.finish_and_clear();
    let to_target = match (s.seconds_to_target, s.steps_to_target) {
        (Some(t), Some(n)) => format!(
            "target {} first reached after {t:.1} s, {n} steps",
            s.target
        ),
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
    let TrainedRun {
        cfg, policy, meta, ..
    } = TrainedRun::open(&args.run)?;
    let make = || crate::tasks::make(&cfg.env);
    let final_seed = rand::Rng::random(&mut crate::rng::stream(cfg.seed, streams::FINAL_EVAL));
    let episodes = args.episodes.unwrap_or(cfg.final_eval_episodes);
    let opts = EpisodeOptions {
        episodes,
        seed: args.seed.unwrap_or(final_seed),
        deterministic: cfg.eval_deterministic && !args.stochastic,
        record: args.controls.is_some(),
    };
    let eps = run_episodes(&make, policy.as_ref(), &opts)?;
    if let Some(path) = &args.controls {
        write_controls(&eps[0].actions, &cfg.env, path)?;
    }
    let qfi = match mean_final_qfi(&eps) {
        Some(q) => format!(", mean final QFI {q:.4}"),
        None => String::new(),
    };
    println!(
        "{} {} (checkpoint at iteration {}): mean return {:.2} ± {:.2} over {} episodes{qfi}",
        cfg.env,
        cfg.algo.name(),
        meta.iteration,
        mean_return(&eps),
        std_return(&eps),
        episodes
    );
    Ok(())
}

/// The evaluation's first episode's continuous actions as a controls CSV (`u0,u1,…` header,
/// one row per step, written by [`crate::sensor::controls::write_controls`]), so
/// `qgail sensor qfi --controls` replays exactly the evaluated episode.
fn write_controls(actions: &[Action], env_id: &str, path: &Path) -> Result<()> {
    let Space::Box { low, .. } = crate::tasks::make(env_id)?.action_space() else {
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
