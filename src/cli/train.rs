//! `qgail train`: QGAIL or classical GAIL from a preset.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;

use super::progress::{bar, reporter};
use crate::gail::config::GailConfig;
use crate::gail::expert::{expert_algo, expert_path};
use crate::gail::run::train;
use crate::gail::run_dir::RunDir;
use crate::gail::trained::pin_expert;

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
    /// Train into exactly this directory instead of a new one under `--out-dir`: a finished
    /// run of the same config there is reported and left alone, an interrupted one is
    /// resumed, an empty or missing directory starts the run (`qgail reproduce` uses this).
    #[arg(long, value_name = "DIR", conflicts_with = "resume")]
    pub run_dir: Option<PathBuf>,
    /// Where the presets' experts are recorded and reused (default: `$QGAIL_EXPERTS`, else
    /// the user data directory's `qgail/experts`, e.g. `~/.local/share/qgail/experts`).
    #[arg(long, value_name = "DIR")]
    pub experts_dir: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: TrainArgs) -> Result<()> {
    // Config first, then the expert, and only then a new run directory, so a bad config or
    // expert leaves nothing behind. The expert comes before `--run-dir`'s comparison of
    // configs, as a run's config names its expert file and checksum.
    let (mut cfg, mut existing) = match &args.resume {
        Some(dir) => {
            if !args.sets.is_empty() || args.seed.is_some() {
                bail!("--resume continues a run with its saved config; --set and --seed are not allowed with it");
            }
            let run = RunDir::open(dir)?;
            // Fail at once when another process is writing the run.
            run.lock()?;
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
    if existing.is_none() && args.run_dir.is_none() {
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
    if let (None, Some(dir)) = (&existing, &args.run_dir) {
        existing = match fixed_run_dir(dir, &cfg)? {
            FixedRun::Finished(summary) => {
                println!("{}: finished before ({summary})", dir.display());
                return Ok(());
            }
            FixedRun::Resume(run) | FixedRun::Fresh(run) => Some(run),
        };
    }
    let resume = existing.as_ref().is_some_and(RunDir::has_checkpoint);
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

/// What `--run-dir DIR` finds.
enum FixedRun {
    /// A finished run of this config (its summary's one-line form).
    Finished(String),
    /// An interrupted run of this config with a checkpoint.
    Resume(RunDir),
    /// A new run, its config written.
    Fresh(RunDir),
}

/// Look into `dir` for `cfg` (see [`TrainArgs::run_dir`]); another config there is an error.
fn fixed_run_dir(dir: &Path, cfg: &GailConfig) -> Result<FixedRun> {
    let run = RunDir::at(dir.to_path_buf());
    if run.file(crate::gail::run_dir::CONFIG).is_file() {
        run.lock()?;
        let old = run.read_config()?;
        if old != *cfg {
            bail!(
                "{} holds a run of another config; remove it or choose another --run-dir",
                dir.display()
            );
        }
        if let Ok(s) = run.read_summary() {
            if s.iterations == cfg.iterations || cfg.stop_at_target {
                return Ok(FixedRun::Finished(format!(
                    "mean return {:.2}",
                    s.mean_return
                )));
            }
        }
        if run.has_checkpoint() {
            return Ok(FixedRun::Resume(run));
        }
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    run.write_config(cfg)?;
    Ok(FixedRun::Fresh(run))
}
