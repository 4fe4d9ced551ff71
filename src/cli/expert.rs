//! `qgail expert`: train an expert (or load one with `--from`) and record demonstrations.
//!
//! Outputs, next to `--out FILE.npz`:
//! - `FILE.npz` — the demonstrations (schema: `docs/expert-npz.md`);
//! - `FILE.safetensors` — the expert checkpoint (reload with `--from`);
//! - `FILE.metrics.csv` — one line per training iteration;
//! - `FILE.json` — summary: mean return, wall time and environment steps of training.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context};
use candle_core::Device;
use clap::{Args, ValueEnum};
use serde::{de::DeserializeOwned, Serialize};

use crate::envs::{Env, EnvError};
use crate::nn::{load_checkpoint, save_checkpoint};
use crate::policy::mlp::{MlpPolicy, MlpPolicyConfig};
use crate::policy::Policy;
use crate::rl::demos::Demonstrations;
use crate::rl::episodes::run_episodes;
use crate::rl::a3c_ppo::{self, A3cPpoConfig, GaussianPolicy};
use crate::rl::dqn::{self, DqnConfig, QNetwork};
use crate::rl::ppo::{self, IterationLog, PpoConfig};

/// Which expert to build.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ExpertAlgo {
    /// PPO (CartPole-v1, Acrobot-v1; the paper's choice for them).
    Ppo,
    /// DQN (MountainCar-v0).
    Dqn,
    /// Parallel-worker PPO (the paper's "A3C+PPO", quantum sensor).
    #[value(name = "a3c-ppo")]
    A3cPpo,
    /// Follow the GRAPE optimal controls (quantum sensor only).
    Grape,
}

impl ExpertAlgo {
    pub fn name(self) -> &'static str {
        match self {
            Self::Ppo => "ppo",
            Self::Dqn => "dqn",
            Self::A3cPpo => "a3c-ppo",
            Self::Grape => "grape",
        }
    }
}

#[derive(Debug, Args)]
pub struct ExpertArgs {
    /// Task id: CartPole-v1, MountainCar-v0, Acrobot-v1, sensor-dephasing, sensor-emission.
    #[arg(long)]
    pub env: String,
    /// Expert algorithm.
    #[arg(long, value_enum)]
    pub algo: ExpertAlgo,
    /// Episodes to record.
    #[arg(long, default_value_t = 100)]
    pub episodes: usize,
    /// Output demonstrations file (.npz); the checkpoint, metrics and summary go beside it.
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of training and recording.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Load this expert checkpoint (.safetensors written by `qgail expert`) instead of training.
    #[arg(long)]
    pub from: Option<PathBuf>,
    /// Override a hyperparameter of the preset, e.g. `--set num_envs=16` or
    /// `--set update.num_epochs=10` (TOML values; repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Record sampled actions instead of the deterministic (argmax / mean) ones.
    #[arg(long)]
    pub stochastic: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// What a trained or loaded expert reports.
struct Trained {
    policy: Box<dyn Policy>,
    /// Named variables for the checkpoint, plus metadata (None: nothing to save).
    checkpoint: Option<(Vec<(String, candle_core::Var)>, BTreeMap<String, String>)>,
    train_wall_seconds: f64,
    train_env_steps: u64,
    reached_target: Option<(u64, f64)>,
}

pub fn run(args: ExpertArgs) -> anyhow::Result<()> {
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    // Fail on an unknown environment before any training.
    crate::tasks::make(&args.env)?;
    let device = Device::Cpu;
    let env_id = args.env.clone();
    let make_env = move || crate::tasks::make(&env_id);
    let metrics_path = sibling(&args.out, "metrics.csv");
    let trained = match (args.algo, &args.from) {
        (ExpertAlgo::Ppo, Some(ck)) => load_ppo(ck, &args.env, &device)?,
        (ExpertAlgo::Ppo, None) => train_ppo(&args, &make_env, &metrics_path, &device)?,
        (ExpertAlgo::Grape, _) => return grape_expert(&args),
        // Dispatch points for the `dqn` engineer (src/rl/dqn.rs, src/rl/a3c_ppo.rs).
        (ExpertAlgo::Dqn, Some(ck)) => load_dqn(ck, &args.env)?,
        (ExpertAlgo::Dqn, None) => dqn_expert(&args, &make_env, &metrics_path)?,
        (ExpertAlgo::A3cPpo, Some(ck)) => load_a3c_ppo(ck, &args.env)?,
        (ExpertAlgo::A3cPpo, None) => a3c_ppo_expert(&args, &make_env, &metrics_path)?,
    };
    let t0 = Instant::now();
    let eps = run_episodes(
        &make_env,
        trained.policy.as_ref(),
        args.episodes,
        args.episodes.min(32),
        args.seed.wrapping_add(1_000_003),
        !args.stochastic,
        true,
        &device,
    )?;
    let record_seconds = t0.elapsed().as_secs_f64();
    let demos =
        Demonstrations::from_episodes(&args.env, args.algo.name(), Some(args.seed as i64), &eps);
    demos.save(&args.out)?;
    if let Some((vars, meta)) = &trained.checkpoint {
        save_checkpoint(&sibling(&args.out, "safetensors"), vars, meta)?;
    }
    let returns = &demos.episode_returns;
    let mean = demos.mean_return();
    let std =
        (returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / returns.len() as f64).sqrt();
    let summary = serde_json::json!({
        "env_id": args.env,
        "algo": args.algo.name(),
        "seed": args.seed,
        "episodes": demos.num_episodes(),
        "mean_return": mean,
        "std_return": std,
        "min_return": returns.iter().cloned().fold(f64::INFINITY, f64::min),
        "deterministic": !args.stochastic,
        "train_wall_seconds": trained.train_wall_seconds,
        "train_env_steps": trained.train_env_steps,
        "reached_target_env_steps": trained.reached_target.map(|r| r.0),
        "reached_target_wall_seconds": trained.reached_target.map(|r| r.1),
        "record_wall_seconds": record_seconds,
        "from_checkpoint": args.from,
    });
    crate::nn::checkpoint::write_atomic(
        &sibling(&args.out, "json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )
    .with_context(|| format!("writing the summary beside {}", args.out.display()))?;
    println!(
        "{} {}: mean return {mean:.2} ± {std:.2} over {} episodes; training {:.2} s, {} env steps -> {}",
        args.env,
        args.algo.name(),
        demos.num_episodes(),
        trained.train_wall_seconds,
        trained.train_env_steps,
        args.out.display()
    );
    Ok(())
}

fn train_ppo(
    args: &ExpertArgs,
    make_env: &dyn Fn() -> Result<Box<dyn Env>, EnvError>,
    metrics_path: &Path,
    device: &Device,
) -> anyhow::Result<Trained> {
    let cfg: PpoConfig = apply_overrides(PpoConfig::for_env(&args.env), &args.set)?;
    cfg.validate()?;
    if let Some(dir) = metrics_path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let mut csv = std::io::BufWriter::new(
        std::fs::File::create(metrics_path)
            .with_context(|| format!("creating {}", metrics_path.display()))?,
    );
    writeln!(csv, "{}", METRICS_HEADER)?;
    let iterations = cfg.total_timesteps / (cfg.num_envs * cfg.num_steps) as u64;
    let bar = if args.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(iterations)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:30} {pos}/{len} it  {msg}  [{elapsed_precise} < {eta}]",
        )
        .expect("static template"),
    );
    let mut io_err = None;
    let mut on_iter = |l: &IterationLog| {
        if let Err(e) = write_metrics(&mut csv, l) {
            io_err.get_or_insert(e);
        }
        bar.set_position(l.iteration as u64);
        let eval = l
            .eval_return
            .map_or(String::new(), |r| format!(" eval {r:.1}"));
        bar.set_message(format!(
            "return {:.1}{eval}  {:.0} sps",
            l.episodic_return, l.sps
        ));
    };
    let out = ppo::train(make_env, &cfg, args.seed, device, &mut on_iter)?;
    bar.finish_and_clear();
    if let Some(e) = io_err {
        return Err(e).context("writing metrics");
    }
    csv.flush()?;
    let mut vars = out.policy.named_vars();
    vars.extend(out.critic.named_vars());
    let meta = BTreeMap::from([
        ("env_id".to_string(), args.env.clone()),
        ("algo".to_string(), "ppo".to_string()),
        ("ppo_config".to_string(), serde_json::to_string(&cfg)?),
    ]);
    Ok(Trained {
        policy: Box::new(out.policy),
        checkpoint: Some((vars, meta)),
        train_wall_seconds: out.wall_seconds,
        train_env_steps: out.env_steps,
        reached_target: out.reached_target,
    })
}

fn load_ppo(path: &Path, env: &str, device: &Device) -> anyhow::Result<Trained> {
    let ck = load_checkpoint(path, device)?;
    let ck_env = ck
        .meta("env_id")
        .with_context(|| path.display().to_string())?;
    if ck_env != env {
        bail!(
            "{}: checkpoint is for `{ck_env}`, not `{env}`",
            path.display()
        );
    }
    let cfg: PpoConfig = serde_json::from_str(ck.meta("ppo_config")?)
        .with_context(|| format!("{}: metadata `ppo_config`", path.display()))?;
    let probe = crate::tasks::make(env)?;
    let pcfg = MlpPolicyConfig {
        hidden: cfg.policy_hidden.clone(),
        activation: cfg.activation,
        init_log_std: 0.0,
    };
    let policy = MlpPolicy::new(
        probe.observation_space().dim(),
        &probe.action_space(),
        &pcfg,
        &mut crate::rng::rng(0),
        device,
    )?;
    ck.restore(&policy.named_vars())
        .with_context(|| path.display().to_string())?;
    Ok(Trained {
        policy: Box::new(policy),
        checkpoint: None,
        train_wall_seconds: 0.0,
        train_env_steps: 0,
        reached_target: None,
    })
}

/// GRAPE expert for the quantum sensor (needs the `sensor` module's GRAPE).
fn grape_expert(args: &ExpertArgs) -> anyhow::Result<()> {
    bail!(
        "--algo grape for `{}`: the GRAPE expert is not available in this build yet",
        args.env
    )
}

/// DQN expert (`src/rl/dqn.rs`). Preset `zoo` (rl-baselines3-zoo, the default) or `paper`
/// (table D1) with `--set preset=paper`; other `--set` keys are [`DqnConfig`] fields
/// (e.g. `--set total_timesteps=200000`, `--set exploration.end=0.05`).
fn dqn_expert(
    args: &ExpertArgs,
    make_env: &dyn Fn() -> Result<Box<dyn Env>, EnvError>,
    metrics_path: &Path,
) -> anyhow::Result<Trained> {
    let (preset, sets) = split_preset(&args.set, "zoo");
    let mut base = DqnConfig::preset(&preset)?;
    base.seed = args.seed;
    let cfg: DqnConfig = apply_overrides(base, &sets)?;
    cfg.validate()?;
    let (mut env, mut eval_env) = (make_env()?, make_env()?);
    let mut csv = metrics_writer(metrics_path)?;
    let bar = progress(args.quiet, cfg.total_timesteps as u64, "steps");
    let mut io_err = None;
    let out = dqn::train(&cfg, env.as_mut(), eval_env.as_mut(), |row| {
        if let Err(e) = csv.serialize(row).and_then(|_| csv.flush().map_err(csv::Error::from)) {
            io_err.get_or_insert(e);
        }
        bar.set_position(row.step as u64);
        bar.set_message(format!("ε {:.3}  eval {:.1}  {:.0} sps", row.epsilon, row.eval_return, row.steps_per_second));
    })?;
    bar.finish_and_clear();
    if let Some(e) = io_err {
        return Err(e).context("writing metrics");
    }
    csv.flush()?;
    eprintln!(
        "dqn ({preset} preset): best greedy evaluation {:.2} over {} episodes; {} gradient steps",
        out.best_eval_return, cfg.eval_episodes, out.gradient_steps
    );
    let target = (args.env == "MountainCar-v0").then_some(-110.0);
    let reached_target = target.and_then(|t| {
        out.log.iter().find(|r| r.eval_return >= t).map(|r| (r.step as u64, r.wall_seconds))
    });
    let (vars, mut meta) = out.q_net.checkpoint_entries();
    meta.insert("env_id".into(), args.env.clone());
    meta.insert("dqn_config".into(), serde_json::to_string(&cfg)?);
    Ok(Trained {
        policy: Box::new(out.q_net),
        checkpoint: Some((vars, meta)),
        train_wall_seconds: out.wall_seconds,
        train_env_steps: out.env_steps as u64,
        reached_target,
    })
}

fn load_dqn(path: &Path, env: &str) -> anyhow::Result<Trained> {
    check_checkpoint_env(path, env)?;
    let q_net = QNetwork::load(path)?;
    Ok(Trained {
        policy: Box::new(q_net),
        checkpoint: None,
        train_wall_seconds: 0.0,
        train_env_steps: 0,
        reached_target: None,
    })
}

/// Parallel-worker "A3C+PPO" expert (`src/rl/a3c_ppo.rs`), table D1's preset; `--set` keys
/// are [`A3cPpoConfig`] fields (e.g. `--set iterations=500`, `--set steps_per_worker=100`
/// for T = 10).
fn a3c_ppo_expert(
    args: &ExpertArgs,
    make_env: &dyn Fn() -> Result<Box<dyn Env>, EnvError>,
    metrics_path: &Path,
) -> anyhow::Result<Trained> {
    let mut base = A3cPpoConfig::paper();
    base.seed = args.seed;
    let cfg: A3cPpoConfig = apply_overrides(base, &args.set)?;
    cfg.validate()?;
    let envs = (0..cfg.workers).map(|_| make_env()).collect::<Result<Vec<_>, _>>()?;
    let mut eval_env = make_env()?;
    let mut csv = metrics_writer(metrics_path)?;
    let bar = progress(args.quiet, cfg.iterations as u64, "it");
    let mut io_err = None;
    let out = a3c_ppo::train(&cfg, envs, eval_env.as_mut(), |row| {
        if let Err(e) = csv.serialize(row).and_then(|_| csv.flush().map_err(csv::Error::from)) {
            io_err.get_or_insert(e);
        }
        bar.set_position(row.iteration as u64);
        bar.set_message(format!(
            "return {:.2}  final QFI {:.4}  σ {:.3}  {:.0} sps",
            row.episodic_return, row.episodic_final_qfi, row.std_mean, row.steps_per_second
        ));
    })?;
    bar.finish_and_clear();
    if let Some(e) = io_err {
        return Err(e).context("writing metrics");
    }
    csv.flush()?;
    eprintln!(
        "a3c-ppo: best deterministic episode: return {:.3}, final QFI {:.4}",
        out.best_eval_return, out.best_eval_final_qfi
    );
    let (vars, mut meta) = out.policy.checkpoint_entries();
    meta.insert("env_id".into(), args.env.clone());
    meta.insert("a3c_ppo_config".into(), serde_json::to_string(&cfg)?);
    Ok(Trained {
        policy: Box::new(out.policy),
        checkpoint: Some((vars, meta)),
        train_wall_seconds: out.wall_seconds,
        train_env_steps: out.env_steps as u64,
        reached_target: None,
    })
}

fn load_a3c_ppo(path: &Path, env: &str) -> anyhow::Result<Trained> {
    check_checkpoint_env(path, env)?;
    let policy = GaussianPolicy::load(path)?;
    Ok(Trained {
        policy: Box::new(policy),
        checkpoint: None,
        train_wall_seconds: 0.0,
        train_env_steps: 0,
        reached_target: None,
    })
}

/// `--set preset=NAME` picks a preset (removed from the overrides); `default` otherwise.
fn split_preset(sets: &[String], default: &str) -> (String, Vec<String>) {
    let mut preset = default.to_string();
    let mut rest = Vec::new();
    for s in sets {
        match s.split_once('=') {
            Some(("preset", v)) => preset = v.trim().trim_matches('"').to_string(),
            _ => rest.push(s.clone()),
        }
    }
    (preset, rest)
}

/// The checkpoint at `path` must have been written for `env`.
fn check_checkpoint_env(path: &Path, env: &str) -> anyhow::Result<()> {
    let ck = load_checkpoint(path, &Device::Cpu)?;
    let ck_env = ck.meta("env_id").with_context(|| path.display().to_string())?;
    if ck_env != env {
        bail!("{}: checkpoint is for `{ck_env}`, not `{env}`", path.display());
    }
    Ok(())
}

fn metrics_writer(path: &Path) -> anyhow::Result<csv::Writer<std::fs::File>> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))
}

fn progress(quiet: bool, len: u64, unit: &str) -> indicatif::ProgressBar {
    let bar = if quiet { indicatif::ProgressBar::hidden() } else { indicatif::ProgressBar::new(len) };
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{bar:30}} {{pos}}/{{len}} {unit}  {{msg}}  [{{elapsed_precise}} < {{eta}}]"
        ))
        .expect("static template"),
    );
    bar
}

const METRICS_HEADER: &str =
    "iteration,env_steps,wall_seconds,sps,episodic_return,episodes,learning_rate,clip_coef,\
eval_return,policy_loss,value_loss,entropy,approx_kl,clip_fraction,explained_variance,grad_norms";

fn write_metrics(w: &mut impl Write, l: &IterationLog) -> std::io::Result<()> {
    let s = &l.stats;
    let norms: Vec<String> = s
        .grad_norms
        .iter()
        .map(|(n, v)| format!("{n}={v:.4}"))
        .collect();
    writeln!(
        w,
        "{},{},{:.3},{:.0},{:.3},{},{:.6},{:.4},{},{:.5},{:.5},{:.5},{:.6},{:.4},{:.4},{}",
        l.iteration,
        l.env_steps,
        l.wall_seconds,
        l.sps,
        l.episodic_return,
        l.episodes,
        l.learning_rate,
        l.clip_coef,
        l.eval_return.map_or(String::new(), |r| format!("{r:.2}")),
        s.policy_loss,
        s.value_loss,
        s.entropy,
        s.approx_kl,
        s.clip_fraction,
        s.explained_variance,
        norms.join(";")
    )
}

/// `FILE.npz` → `FILE.<ext>`.
pub fn sibling(out: &Path, ext: &str) -> PathBuf {
    out.with_extension(ext)
}

/// Apply `key=value` overrides (dotted keys for nested tables, TOML values) to a config.
pub fn apply_overrides<T: Serialize + DeserializeOwned>(
    cfg: T,
    sets: &[String],
) -> anyhow::Result<T> {
    if sets.is_empty() {
        return Ok(cfg);
    }
    let mut root = toml::Value::try_from(&cfg)?;
    for s in sets {
        let (key, raw) = s
            .split_once('=')
            .with_context(|| format!("--set `{s}`: expected KEY=VALUE"))?;
        let value: toml::Value = toml::from_str::<toml::Table>(&format!("v = {raw}"))
            .map(|mut t| t.remove("v").expect("just parsed"))
            .unwrap_or_else(|_| toml::Value::String(raw.to_string()));
        let mut node = &mut root;
        let parts: Vec<&str> = key.trim().split('.').collect();
        for (i, p) in parts.iter().enumerate() {
            let table = node
                .as_table_mut()
                .with_context(|| format!("--set `{key}`: `{p}` is not a table"))?;
            if i + 1 == parts.len() {
                table.insert(p.to_string(), value.clone());
                break;
            }
            node = table
                .get_mut(*p)
                .with_context(|| format!("--set `{key}`: unknown key `{p}`"))?;
        }
        // Check after each override so that an error names the key that caused it.
        if let Err(e) = root.clone().try_into::<T>() {
            bail!("--set `{s}`: {}", e.message().trim());
        }
    }
    root.try_into()
        .map_err(|e: toml::de::Error| anyhow::anyhow!("--set: {}", e.message()))
}
