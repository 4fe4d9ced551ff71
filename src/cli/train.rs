//! `qgail train`: QGAIL or classical GAIL from a preset.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use qgail_core::gail::launch::{prepare, ConfigSource, Event, Prepared, RunRequest, RunTarget};
use qgail_core::gail::run_dir::CURVE;

use super::progress::bar;

/// Train QGAIL or classical GAIL.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// A built-in preset's name (`qgail presets` lists them) or a TOML file (a path with a
    /// `/` or the `.toml` extension; every key is documented in `docs/training.md` and `crates/qgail-core/src/gail/config/`).
    #[arg(long, value_name = "NAME|FILE", default_value = qgail_core::presets::DEFAULT)]
    pub config: String,
    /// Seed (overrides the preset's `seed`).
    #[arg(long, value_parser = super::parse_seed)]
    pub seed: Option<u64>,
    /// Override a preset key, e.g. `--set ppo.epochs=10 --set policy.layers=3`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Parent directory of run directories.
    #[arg(long, default_value = "runs")]
    pub out_dir: PathBuf,
    /// Continue the run in this directory from its last checkpoint (its config is reused,
    /// so `--config`, `--seed` and `--set` are refused with it).
    #[arg(long, value_name = "RUN_DIR", conflicts_with_all = ["config", "seed", "sets"])]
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
    /// Also log every iteration elsewhere: `tensorboard` writes TensorBoard event files
    /// into the run directory's `tensorboard/` (`tensorboard --logdir RUN_DIR`).
    #[arg(long, value_enum, value_name = "SINK")]
    pub log: Vec<LogSink>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Where `--log` sends the metrics besides `metrics.csv`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LogSink {
    Tensorboard,
}

impl TrainArgs {
    /// The library's request for these flags.
    pub fn request(&self) -> RunRequest {
        let target = match (&self.resume, &self.run_dir) {
            (Some(dir), _) => RunTarget::Resume(dir.clone()),
            (None, Some(dir)) => RunTarget::Fixed(dir.clone()),
            (None, None) => RunTarget::NewUnder(self.out_dir.clone()),
        };
        RunRequest {
            config: ConfigSource::Named(self.config.clone()),
            sets: self.sets.clone(),
            seed: self.seed,
            experts_dir: self.experts_dir.clone(),
            target,
            tensorboard: None,
        }
    }
}

pub fn run(args: TrainArgs) -> Result<()> {
    let expert_bar = bar(args.quiet, 0, "it", "expert");
    let launch = match prepare(&args.request(), &mut |e| match e {
        Event::RecordingExpert {
            env,
            algo,
            seed,
            path,
        } if !args.quiet => {
            expert_bar.set_prefix(format!("expert for {env}"));
            eprintln!(
                "{env}: recording the {} expert (seed {seed}) into {}",
                algo.name(),
                path.display()
            );
        }
        Event::ExpertProgress {
            position,
            length,
            message,
        } => {
            expert_bar.set_length(length);
            expert_bar.set_position(position);
            expert_bar.set_message(message.to_string());
        }
        _ => {}
    })? {
        Prepared::Finished { run, summary } => {
            // A plot lost to a full disk (or removed) is drawn again from metrics.csv.
            let curve = run.file(CURVE);
            if !crate::plot::is_whole_png(&curve) {
                crate::plot::curves::write_curve(&run.read_config()?, &run)?;
                if !args.quiet {
                    eprintln!(
                        "{}: drawn again (it was missing or damaged)",
                        curve.display()
                    );
                }
            }
            out!(
                "{}: finished before (mean return {:.2})",
                run.path.display(),
                summary.mean_return
            )?;
            return Ok(());
        }
        Prepared::Ready(launch) => *launch,
    };
    let mut launch = launch;
    if args.log.contains(&LogSink::Tensorboard) {
        launch.tensorboard = Some(launch.run.path.join("tensorboard"));
    }
    expert_bar.finish_and_clear();
    let cfg = launch.cfg.clone();
    if !args.quiet {
        eprintln!(
            "{}: imitating {} expert episodes (mean return {:.1}) from {}; run directory {}",
            cfg.env,
            launch.expert.episodes,
            launch.expert.mean_return,
            cfg.expert,
            launch.run.path.display()
        );
    }
    let bar = bar(
        args.quiet,
        cfg.iterations as u64,
        "it",
        &format!("{} {}", cfg.env, cfg.algo.name()),
    );
    let (run, s) = launch.train(&mut |e| {
        if let Event::Iteration(r) = e {
            bar.set_position(r.iteration as u64);
            bar.set_message(format!(
                "eval {:.1}  train {:.1}  D(e) {:.2} D(π) {:.2}",
                r.eval_return, r.train_return, r.d_expert, r.d_policy
            ));
        }
    })?;
    bar.finish_and_clear();
    crate::plot::curves::write_curve(&cfg, &run)?;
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
    out!(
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
    )?;
    Ok(())
}
