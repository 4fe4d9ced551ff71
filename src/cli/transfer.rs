//! `qgail reproduce transfer`'s own flags and its run (the library's
//! `reproduce::transfer` does the work; this file parses flags and prints).

use std::path::Path;

use anyhow::Result;
use clap::Args;

use super::progress::{bar, reporter};
use crate::reproduce::plan::Presets;
use crate::reproduce::transfer::{self, TransferOptions};

/// What `qgail reproduce transfer` does and how it counts (its `--help`).
const TRANSFER_HELP: &str = "\
reproduce transfer (paper appendix E), per preset, tuning seed and noise model
depolarizing:p,readout:R: (a) the noiselessly trained preset evaluated on the device,
(b) it fine-tuned on the device for K iterations, (c) the paper's algorithm trained on the
device from scratch (no warm start) until it has spent the circuit executions of (a) and (b)
together (a budget stop, never a stop on the return; at most the preset's iterations).
--seeds defaults to the tuning seeds 0..2 there; seeds from 100 on are refused. One job at a
time; finished runs and evaluations (evals/) are reused; --collect DIR redraws DIR's
transfer.md, transfer.csv and figures/transfer.png.

Shot budget S: S shots per measurement basis for every circuit execution. Every evaluation
samples S shots from the noisy circuit. Training (b) and (c) uses the exact density-matrix
gradient of exact expectations, a simulator's shortcut a device cannot run, and is charged
what a device would have spent: all its executions (rollouts, minibatches, periodic
evaluations) plus those the parameter-shift rule needs for the same gradients, S shots per
basis each. So S changes the evaluations and the charge, not the training (docs/noise.md).";

/// The transfer study's flags (with `reproduce transfer`).
#[derive(Debug, Args)]
#[command(next_help_heading = "Transfer study (reproduce transfer)", after_long_help = TRANSFER_HELP)]
pub struct TransferArgs {
    /// Presets of the study (QC or CQC policies).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "cartpole_qgail,acrobot_qgail,sensor_dephasing_qgail"
    )]
    pub presets: Vec<String>,
    /// Depolarizing rates p after every gate, one noise model each.
    #[arg(long, value_delimiter = ',', default_value = "0.01,0.03,0.1")]
    pub strengths: Vec<f64>,
    /// Readout error added to every noise model (0: none).
    #[arg(long, default_value_t = 0.02)]
    pub readout: f64,
    /// Shot budgets S: shots per measurement basis and circuit execution (see below).
    #[arg(long, value_delimiter = ',', default_value = "100,1000")]
    pub shots: Vec<u64>,
    /// K: iterations of fine-tuning on the device.
    #[arg(long, value_name = "K", default_value_t = 5)]
    pub finetune_iterations: usize,
    /// Episodes of each evaluation on the classic tasks.
    #[arg(long, default_value_t = 20)]
    pub episodes: usize,
    /// Episodes of each evaluation on the sensor (deterministic but for the shots).
    #[arg(long, default_value_t = 4)]
    pub sensor_episodes: usize,
    /// Train the parents for this many iterations (a smoke test of the pipeline).
    #[arg(long, hide = true)]
    pub parent_iterations: Option<usize>,
    /// At most this many iterations for (c) (default: the preset's).
    #[arg(long, hide = true)]
    pub scratch_iterations: Option<usize>,
    /// Override a config key of both noisy arms, (b) and (c) alike (repeatable), e.g.
    /// `--noisy-set ppo.epochs=1`: a reduced setting for a preset whose training under noise
    /// would cost hours; the runs' config.toml records it.
    #[arg(long = "noisy-set", value_name = "KEY=VALUE")]
    pub noisy_sets: Vec<String>,
}

impl TransferArgs {
    /// The study's options for these flags, `seeds` and the presets.
    pub fn options(&self, configs: Presets, seeds: Vec<u64>) -> TransferOptions {
        TransferOptions {
            configs,
            presets: self.presets.clone(),
            strengths: self.strengths.clone(),
            readout: self.readout,
            shots: self.shots.clone(),
            iterations: self.finetune_iterations,
            seeds,
            episodes: self.episodes,
            sensor_episodes: self.sensor_episodes,
            parent_iterations: self.parent_iterations,
            scratch_iterations: self.scratch_iterations,
            noisy_sets: self.noisy_sets.clone(),
        }
    }
}

/// `--plan`: every line with its estimate, the total on stderr.
pub fn plan(opts: &TransferOptions, out: &Path) -> Result<()> {
    opts.validate()?;
    let exe = std::env::current_exe()?.display().to_string();
    let lines = transfer::cells::plan_lines(opts, &exe, out)?;
    for (l, s) in &lines {
        out!("{l}  # ~{s:.0} s")?;
    }
    let total: f64 = lines.iter().map(|(_, s)| s).sum();
    eprintln!(
        "{} lines ({} cells); estimated {:.2} CPU hours on this machine ({total:.0} CPU seconds, one job at a time); (c)'s budget is set once (a) and (b) have run",
        lines.len(),
        transfer::cells::cells(opts).len(),
        total / 3600.0
    );
    Ok(())
}

/// Run (or with `collect` redraw) the study into `out`.
pub fn run(opts: &TransferOptions, out: &Path, collect: bool) -> Result<()> {
    let exe = std::env::current_exe()?;
    let bar = bar(false, 0, "jobs", "transfer");
    let r = transfer::run(opts, out, &exe, collect, &mut reporter(&bar))?;
    bar.finish_and_clear();
    for m in &r.missing {
        eprintln!("not run: {m}");
    }
    out!(
        "{} jobs trained, {} reused, {} evaluations made; {} cells missing",
        r.trained,
        r.reused,
        r.measured,
        r.missing.len()
    )?;
    for p in &r.written {
        out!("  {}", p.display())?;
    }
    Ok(())
}
