//! `qgail eval`: a trained run's policy on the true reward, optionally with its circuit on
//! a noisy device (`--noise`, `--shots`; QC and CQC runs).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{ArgGroup, Args};

use crate::device::QuantumRun;
use qgail_core::envs::{Action, Space};
use qgail_core::gail::trained::final_eval_seed;
use qgail_core::gail::trained::TrainedRun;
use qgail_core::noise::{Method, NoiseModel, Simulation};
use qgail_core::policy::Policy;
use qgail_core::rl::episodes::{
    mean_final_qfi, mean_return, run_episodes, std_return, EpisodeOptions,
};

/// Evaluate a trained run's checkpoint on the true reward.
#[derive(Debug, Args)]
#[command(group(ArgGroup::new("noisy").args(["noise", "shots"]).multiple(true)))]
pub struct EvalArgs {
    /// Run directory (holds `config.toml` and `checkpoint.safetensors`).
    #[arg(long = "run", value_name = "DIR")]
    pub run: PathBuf,
    /// Evaluation episodes (default: the run's `final_eval_episodes`).
    #[arg(long)]
    pub episodes: Option<usize>,
    /// Seed of the evaluation episodes (default: the run's own final-evaluation seed, so
    /// `qgail eval --run DIR` reproduces `summary.json` exactly).
    #[arg(long, value_parser = super::parse_seed)]
    pub seed: Option<u64>,
    /// Sample actions instead of taking the most likely one.
    #[arg(long)]
    pub stochastic: bool,
    /// Continuous-control tasks (the sensor): also write the actions of the first evaluation
    /// episode to this CSV, one row per step, a column per control.
    /// `qgail sensor qfi --controls FILE` reads it back, e.g. to compare with GRAPE.
    #[arg(long, value_name = "CSV")]
    pub controls: Option<PathBuf>,
    /// Run the policy circuit under this noise model, e.g. `depolarizing:0.01`,
    /// `depolarizing:0.001/0.01,amplitude-damping:0.002,readout:0.02` (docs/noise.md).
    /// QC and CQC runs only.
    #[arg(long, value_name = "MODEL", value_parser = NoiseModel::parse)]
    pub noise: Option<NoiseModel>,
    /// Estimate every expectation from N shots per measurement basis (with or without
    /// `--noise`).
    #[arg(long, value_name = "N")]
    pub shots: Option<u64>,
    /// How the noisy circuit is simulated: `density-matrix` (exact) or `trajectories:T`.
    #[arg(long, value_name = "METHOD", value_parser = Method::parse, requires = "noisy")]
    pub noise_method: Option<Method>,
    /// Seed of the trajectories and shots.
    #[arg(long, value_name = "S", requires = "noisy")]
    pub noise_seed: Option<u64>,
}

impl EvalArgs {
    fn is_noisy(&self) -> bool {
        self.noise.is_some() || self.shots.is_some()
    }

    /// The noise model and simulation of `--noise`, `--shots`, `--noise-method`, `--noise-seed`.
    fn device(&self) -> Result<(NoiseModel, Simulation)> {
        let method = self.noise_method.unwrap_or(Method::DensityMatrix);
        let mut sim = Simulation::density_matrix()
            .with_method(method)?
            .with_seed(self.noise_seed.unwrap_or(0));
        if let Some(s) = self.shots {
            sim = sim.with_shots(s).context("--shots")?;
        }
        Ok((self.noise.unwrap_or_else(NoiseModel::ideal), sim))
    }
}

pub fn eval(args: EvalArgs) -> Result<()> {
    if let Some(path) = &args.controls {
        qgail_core::output::check("--controls", path, None)?;
    }
    let (cfg, which, policy, device) = if args.is_noisy() {
        let (model, sim) = args.device()?;
        let qr = QuantumRun::open(&args.run)?;
        let noisy: Box<dyn Policy> = Box::new(qr.noisy(model, sim));
        let shots = sim.shots().map_or("exact".into(), |s| format!("{s} shots"));
        let how = format!(", noise {model} ({}, {shots})", sim.method());
        let which = qr.run.policy_description();
        (qr.run.cfg, which, noisy, how)
    } else {
        let run = TrainedRun::open(&args.run)?;
        let which = run.policy_description();
        (run.cfg, which, run.policy, String::new())
    };
    let continuous = matches!(
        qgail_core::tasks::task(&cfg.env)?.action_space(),
        Space::Box { .. }
    );
    if args.controls.is_some() && !continuous {
        // Refused before the episodes run.
        return Err(usage!(
            "--controls needs a continuous-action task, but {} has discrete actions",
            cfg.env
        ));
    }
    let make = || qgail_core::tasks::make(&cfg.env);
    let final_seed = final_eval_seed(&cfg);
    let episodes = args.episodes.unwrap_or(cfg.final_eval_episodes);
    let opts = EpisodeOptions {
        episodes,
        seed: args.seed.unwrap_or(final_seed),
        deterministic: cfg.eval_deterministic && !args.stochastic,
        record: args.controls.is_some(),
    };
    let start = std::time::Instant::now();
    let eps = run_episodes(&make, policy.as_ref(), &opts)?;
    let secs = start.elapsed().as_secs_f64();
    let steps: usize = eps.iter().map(|e| e.len()).sum();
    // Timing on stderr, so that standard output stays the same from run to run.
    eprintln!(
        "{steps} steps in {secs:.3} s ({:.1} µs per step{})",
        1e6 * secs / steps.max(1) as f64,
        if device.is_empty() {
            ""
        } else {
            " on the noisy device"
        }
    );
    if let Some(path) = &args.controls {
        write_controls(&eps[0].actions, &cfg.env, path)?;
    }
    let qfi = match mean_final_qfi(&eps) {
        Some(q) => format!(", mean final QFI {q:.4}"),
        None => String::new(),
    };
    out!(
        "{} {} ({which}): mean return {:.2} ± {:.2} over {} episodes{qfi}{device}",
        cfg.env,
        cfg.algo.name(),
        mean_return(&eps),
        std_return(&eps),
        episodes
    )?;
    Ok(())
}

/// The evaluation's first episode's continuous actions as a controls CSV (`u0,u1,…` header,
/// one row per step, written by [`qgail_core::sensor::controls::write_controls`]), so
/// `qgail sensor qfi --controls` replays exactly the evaluated episode.
fn write_controls(actions: &[Action], env_id: &str, path: &Path) -> Result<()> {
    let Space::Box { low, .. } = qgail_core::tasks::task(env_id)?.action_space() else {
        return Err(usage!(
            "--controls needs a continuous-action task, but {env_id} has discrete actions"
        ));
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
    qgail_core::sensor::controls::write_controls(path, &names, &rows)
        .with_context(|| format!("cannot write {}", path.display()))?;
    eprintln!("controls of one episode -> {}", path.display());
    Ok(())
}
