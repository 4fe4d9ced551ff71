//! `qgail expert`: train an expert (or load one with `--from`) and record demonstrations
//! ([`qgail_core::rl::experts`]).

use std::path::PathBuf;

use clap::Args;

use super::progress::{bar, reporter};
use qgail_core::rl::experts::{record, ExpertAlgo, ExpertSpec};

#[derive(Debug, Args)]
pub struct ExpertArgs {
    /// Task id: CartPole-v1, MountainCar-v0, Acrobot-v1, sensor-dephasing, sensor-emission.
    #[arg(long)]
    pub env: String,
    /// Expert algorithm.
    #[arg(long, value_parser = super::named(&ExpertAlgo::ALL, |a| a.name()))]
    pub algo: ExpertAlgo,
    /// Episodes to record.
    #[arg(long, default_value_t = 100)]
    pub episodes: usize,
    /// Output demonstrations file (.npz); the checkpoint, metrics and summary go beside it.
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of training and recording.
    #[arg(long, default_value_t = 0, value_parser = super::parse_seed)]
    pub seed: u64,
    /// Load this expert checkpoint (.safetensors written by `qgail expert`) instead of training.
    #[arg(long)]
    pub from: Option<PathBuf>,
    /// Override a hyperparameter of the preset, e.g. `--set num_envs=16` or
    /// `--set ppo.epochs=10`; `--set preset=paper` picks table D1's DQN or A3C+PPO preset.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Reward option of the sensor task used for training and recording (eq 33), e.g.
    /// `--env-set final_factor=100` (the final-step factor C, default 10), `reward_scale=1`
    /// (every step's factor, the paper's 10) or `xi=1.001`.
    /// Only the reward changes, so the demonstrations stay demonstrations of the same task.
    #[arg(long = "env-set", value_name = "KEY=VALUE")]
    pub env_set: Vec<String>,
    /// Record sampled actions instead of the deterministic (argmax / mean) ones.
    #[arg(long)]
    pub stochastic: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: ExpertArgs) -> anyhow::Result<()> {
    let spec = ExpertSpec {
        env: args.env,
        algo: args.algo,
        episodes: args.episodes,
        out: args.out,
        seed: args.seed,
        from: args.from,
        sets: args.set,
        env_set: args.env_set,
        stochastic: args.stochastic,
    };
    let bar = bar(
        args.quiet,
        0,
        "it",
        &format!("{} {}", spec.env, spec.algo.name()),
    );
    let r = record(&spec, &mut reporter(&bar))?;
    bar.finish_and_clear();
    let qfi = r
        .mean_final_qfi
        .map_or(String::new(), |q| format!(", final QFI {q:.4}"));
    out!(
        "{} {}: mean return {:.2} ± {:.2} over {} episodes{qfi}; training {:.2} s, {} env steps -> {}",
        r.env_id,
        r.algo,
        r.mean_return,
        r.std_return,
        r.episodes,
        r.train_wall_seconds,
        r.train_env_steps,
        r.out.display()
    )?;
    Ok(())
}
