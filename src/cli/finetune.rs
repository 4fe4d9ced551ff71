//! `qgail finetune`: a trained run's policy, value network and discriminator trained on
//! under a noise model in a new run directory (the library's `gail::finetune` does the
//! work; this file parses flags and prints).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use qgail_core::gail::config::NoiseMethod;
use qgail_core::gail::finetune::{self, FinetuneRequest, DEFAULT_ITERATIONS};
use qgail_core::gail::launch::Event;

use super::progress::bar;

/// Fine-tune a trained QC or CQC run on a simulated noisy device (paper appendix E).
#[derive(Debug, Args)]
pub struct FinetuneArgs {
    /// The trained run directory (its reported policy, value network and discriminator
    /// are the start).
    #[arg(long, value_name = "DIR")]
    pub run: PathBuf,
    /// The noise model, e.g. `depolarizing:0.001/0.01,readout:0.02` (docs/noise.md).
    #[arg(long, value_name = "MODEL")]
    pub noise: String,
    /// Shots per measurement basis and circuit execution (0: exact expectations); needs
    /// the parameter-shift gradient, the default when shots are given.
    #[arg(long, default_value_t = 0)]
    pub shots: u64,
    /// The circuit gradient: `density-matrix` (exact, the default without shots) or
    /// `parameter-shift` (eq 21 on noisy estimates, the default with shots).
    #[arg(long, value_name = "METHOD")]
    pub noise_method: Option<String>,
    /// With `parameter-shift`: simulate each circuit by T trajectories (0: density matrix).
    #[arg(long, value_name = "T", default_value_t = 0)]
    pub trajectories: u64,
    /// Iterations of Algorithm 1 under noise.
    #[arg(long, default_value_t = DEFAULT_ITERATIONS)]
    pub iterations: usize,
    /// The new run directory (default: a new directory beside the parent run).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// The experts cache (as for `qgail train`).
    #[arg(long, value_name = "DIR")]
    pub experts_dir: Option<PathBuf>,
    /// Override a key of the fine-tuned run's config (repeatable), e.g.
    /// `--set final_eval_episodes=20`; applied after the device and --iterations.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

impl FinetuneArgs {
    /// The library's request for these flags.
    pub fn request(&self) -> Result<FinetuneRequest> {
        let noise_method = match self.noise_method.as_deref() {
            None if self.shots > 0 || self.trajectories > 0 => NoiseMethod::ParameterShift,
            None => NoiseMethod::DensityMatrix,
            Some("density-matrix" | "dm") => NoiseMethod::DensityMatrix,
            Some("parameter-shift" | "param-shift") => NoiseMethod::ParameterShift,
            Some(other) => {
                return Err(usage!(
                    "--noise-method {other}: expected density-matrix or parameter-shift"
                ))
            }
        };
        Ok(FinetuneRequest {
            parent: self.run.clone(),
            noise: self.noise.clone(),
            noise_method,
            shots: self.shots,
            trajectories: self.trajectories,
            iterations: self.iterations,
            out: self.out.clone(),
            experts_dir: self.experts_dir.clone(),
            sets: self.sets.clone(),
        })
    }
}

pub fn run(args: FinetuneArgs) -> Result<()> {
    let req = args.request()?;
    let launch = finetune::prepare(&req, &mut |_| {})?;
    let cfg = launch.cfg.clone();
    if !args.quiet {
        eprintln!(
            "{}: fine-tuning {} under {} ({}); run directory {}",
            cfg.env,
            args.run.display(),
            cfg.policy.noise,
            req.noise_method_name(),
            launch.run.path.display()
        );
    }
    let bar = bar(args.quiet, cfg.iterations as u64, "it", "finetune");
    let (run, s) = launch.train(&mut |e| {
        if let Event::Iteration(r) = e {
            bar.set_position(r.iteration as u64);
            bar.set_message(format!("eval {:.1}", r.eval_return));
        }
    })?;
    bar.finish_and_clear();
    crate::plot::curves::write_curve(&cfg, &run)?;
    let q = s.quantum.clone().unwrap_or_default();
    out!(
        "{} finetune seed {}: mean return {:.2} ± {:.2} over {} episodes; {} iterations, {:.1} s; circuits {} training + {} evaluation, shots {} + {}; {}",
        s.env,
        s.seed,
        s.mean_return,
        s.std_return,
        s.eval_episodes,
        s.iterations,
        s.wall_seconds,
        q.train_circuits,
        q.eval_circuits,
        q.train_shots,
        q.eval_shots,
        run.path.display()
    )?;
    Ok(())
}
