//! `qgail eval`: a trained run's policy on the true reward.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;

use crate::envs::{Action, Space};
use crate::gail::algorithm::streams;
use crate::gail::trained::TrainedRun;
use crate::rl::episodes::{mean_final_qfi, mean_return, run_episodes, std_return, EpisodeOptions};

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
