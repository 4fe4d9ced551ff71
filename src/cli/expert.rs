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
use crate::rl::a3c_ppo::{self, A3cPpoConfig, GaussianPolicy};
use crate::rl::demos::Demonstrations;
use crate::rl::dqn::{self, DqnConfig, QNetwork};
use crate::rl::episodes::{run_episodes, Episode};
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
    /// Reward option of the sensor task used for training and recording (eq 33), e.g.
    /// `--env-set final_factor=100` (the final-step factor C, default 10) or `xi=1.001`.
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

/// Named variables and metadata of an expert checkpoint.
pub type CheckpointData = (Vec<(String, candle_core::Var)>, BTreeMap<String, String>);

/// What an expert produced: the recorded episodes and how it was trained. The `dqn` and
/// `a3c-ppo` dispatch functions return this too; [`record_policy`] records a policy.
pub struct Expert {
    pub episodes: Vec<Episode>,
    /// Named variables and metadata for `FILE.safetensors` (None: nothing to save).
    pub checkpoint: Option<CheckpointData>,
    pub train_wall_seconds: f64,
    pub train_env_steps: u64,
    /// `(env_steps, wall_seconds)` when the training target was first reached.
    pub reached_target: Option<(u64, f64)>,
    /// Extra summary fields (e.g. the sensor's final QFI).
    pub extra: serde_json::Map<String, serde_json::Value>,
}

impl Expert {
    /// Episodes recorded by an expert loaded with `--from` (no training, nothing to save).
    fn loaded(episodes: Vec<Episode>) -> Self {
        Self {
            episodes,
            checkpoint: None,
            train_wall_seconds: 0.0,
            train_env_steps: 0,
            reached_target: None,
            extra: Default::default(),
        }
    }
}

pub fn run(args: ExpertArgs) -> anyhow::Result<()> {
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    // Fail on an unknown environment before any training.
    crate::tasks::make_with(&args.env, &args.env_set)?;
    let device = Device::Cpu;
    let expert = match args.algo {
        ExpertAlgo::Ppo => ppo_expert(&args, &device)?,
        ExpertAlgo::Grape => grape_expert(&args)?,
        // Dispatch points for the `dqn` engineer (src/rl/dqn.rs, src/rl/a3c_ppo.rs).
        ExpertAlgo::Dqn => dqn_expert(&args, &device)?,
        ExpertAlgo::A3cPpo => a3c_ppo_expert(&args, &device)?,
    };
    let demos = Demonstrations::from_episodes(
        &args.env,
        args.algo.name(),
        Some(args.seed as i64),
        &expert.episodes,
    );
    demos.save(&args.out)?;
    if let Some((vars, meta)) = &expert.checkpoint {
        save_checkpoint(&sibling(&args.out, "safetensors"), vars, meta)?;
    }
    let returns = &demos.episode_returns;
    let mean = demos.mean_return();
    let std =
        (returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / returns.len() as f64).sqrt();
    let final_qfi: Vec<f64> = expert
        .episodes
        .iter()
        .filter_map(|e| e.qfi.last().copied())
        .collect();
    let mut summary = serde_json::json!({
        "env_id": args.env,
        "algo": args.algo.name(),
        "seed": args.seed,
        "env_set": args.env_set,
        "episodes": demos.num_episodes(),
        "mean_return": mean,
        "std_return": std,
        "min_return": returns.iter().cloned().fold(f64::INFINITY, f64::min),
        "deterministic": !args.stochastic,
        "train_wall_seconds": expert.train_wall_seconds,
        "train_env_steps": expert.train_env_steps,
        "reached_target_env_steps": expert.reached_target.map(|r| r.0),
        "reached_target_wall_seconds": expert.reached_target.map(|r| r.1),
        "from_checkpoint": args.from,
    });
    if !final_qfi.is_empty() {
        summary["mean_final_qfi"] = (final_qfi.iter().sum::<f64>() / final_qfi.len() as f64).into();
    }
    summary
        .as_object_mut()
        .expect("object")
        .extend(expert.extra.clone());
    crate::nn::checkpoint::write_atomic(
        &sibling(&args.out, "json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )
    .with_context(|| format!("writing the summary beside {}", args.out.display()))?;
    let qfi = summary
        .get("mean_final_qfi")
        .and_then(|q| q.as_f64())
        .map_or(String::new(), |q| format!(", final QFI {q:.4}"));
    println!(
        "{} {}: mean return {mean:.2} ± {std:.2} over {} episodes{qfi}; training {:.2} s, {} env steps -> {}",
        args.env,
        args.algo.name(),
        demos.num_episodes(),
        expert.train_wall_seconds,
        expert.train_env_steps,
        args.out.display()
    );
    Ok(())
}

/// Record `args.episodes` episodes of `policy` (deterministic unless `--stochastic`).
pub fn record_policy(
    args: &ExpertArgs,
    policy: &dyn Policy,
    device: &Device,
) -> anyhow::Result<Vec<Episode>> {
    let (env_id, env_set) = (args.env.clone(), args.env_set.clone());
    let make_env = move || crate::tasks::make_with(&env_id, &env_set);
    Ok(run_episodes(
        &make_env,
        policy,
        args.episodes,
        args.episodes.min(32),
        args.seed.wrapping_add(1_000_003),
        !args.stochastic,
        true,
        device,
    )?)
}

fn ppo_expert(args: &ExpertArgs, device: &Device) -> anyhow::Result<Expert> {
    let (policy, mut expert) = match &args.from {
        Some(ck) => load_ppo(ck, &args.env, device)?,
        None => {
            let (env_id, env_set) = (args.env.clone(), args.env_set.clone());
            let make_env = move || crate::tasks::make_with(&env_id, &env_set);
            train_ppo(args, &make_env, &sibling(&args.out, "metrics.csv"), device)?
        }
    };
    expert.episodes = record_policy(args, &policy, device)?;
    Ok(expert)
}

fn train_ppo(
    args: &ExpertArgs,
    make_env: &dyn Fn() -> Result<Box<dyn Env>, EnvError>,
    metrics_path: &Path,
    device: &Device,
) -> anyhow::Result<(MlpPolicy, Expert)> {
    let cfg: PpoConfig = apply_overrides(PpoConfig::for_env(&args.env), &args.set)?;
    single_threaded_matmuls();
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
    let expert = Expert {
        episodes: Vec::new(),
        checkpoint: Some((vars, meta)),
        train_wall_seconds: out.wall_seconds,
        train_env_steps: out.env_steps,
        reached_target: out.reached_target,
        extra: Default::default(),
    };
    Ok((out.policy, expert))
}

/// The expert MLPs are small: candle's matmuls are faster without a thread pool (and much
/// faster on a loaded machine). `RAYON_NUM_THREADS` set by the user wins.
fn single_threaded_matmuls() {
    if std::env::var_os("RAYON_NUM_THREADS").is_none() {
        std::env::set_var("RAYON_NUM_THREADS", "1");
    }
}

fn load_ppo(path: &Path, env: &str, device: &Device) -> anyhow::Result<(MlpPolicy, Expert)> {
    single_threaded_matmuls();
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
    Ok((policy, Expert::loaded(Vec::new())))
}

/// GRAPE expert for the quantum sensor: optimise the controls with GRAPE (seeded restarts),
/// then record episodes that apply them step by step. The sensor is deterministic, so every
/// episode is the same trajectory; its final QFI is the GRAPE optimum.
fn grape_expert(args: &ExpertArgs) -> anyhow::Result<Expert> {
    if !crate::tasks::SENSOR_IDS.contains(&args.env.as_str()) {
        bail!(
            "--algo grape is for the quantum sensor ({}), not `{}`",
            crate::tasks::SENSOR_IDS.join(", "),
            args.env
        );
    }
    if args.from.is_some() {
        bail!("--algo grape has no checkpoint to load; drop --from");
    }
    let cfg = crate::sensor::make_env(&args.env)?.config().clone();
    let opts = crate::sensor::GrapeOptions {
        seed: args.seed,
        ..Default::default()
    };
    let t0 = Instant::now();
    let result = crate::sensor::grape(&cfg, &opts)?;
    let wall = t0.elapsed().as_secs_f64();
    let mut episodes = Vec::with_capacity(args.episodes);
    for _ in 0..args.episodes {
        let mut env = crate::tasks::make_with(&args.env, &args.env_set)?;
        let mut obs = env.reset(Some(args.seed))?;
        let mut ep = Episode::default();
        for u in &result.controls {
            let action = crate::envs::Action::Continuous(u.clone());
            let step = env.step(&action)?;
            ep.observations
                .push(std::mem::replace(&mut obs, step.observation));
            ep.actions.push(action);
            ep.rewards.push(step.reward);
            ep.qfi.extend(step.info.qfi);
            ep.terminated = step.terminated;
        }
        episodes.push(ep);
    }
    let mut extra = serde_json::Map::new();
    extra.insert("grape_qfi".into(), result.qfi.into());
    extra.insert("no_control_qfi".into(), result.no_control_qfi.into());
    extra.insert("noiseless_limit".into(), result.noiseless_limit.into());
    Ok(Expert {
        episodes,
        checkpoint: None,
        train_wall_seconds: wall,
        train_env_steps: 0,
        reached_target: None,
        extra,
    })
}

/// DQN expert (`src/rl/dqn.rs`): train, or load `--from`, then record greedy episodes.
/// Preset `zoo` (rl-baselines3-zoo, the default) or `paper` (table D1) with
/// `--set preset=paper`; other `--set` keys are [`DqnConfig`] fields
/// (e.g. `--set total_timesteps=200000`, `--set exploration.end=0.05`).
fn dqn_expert(args: &ExpertArgs, device: &Device) -> anyhow::Result<Expert> {
    single_threaded_matmuls();
    if let Some(path) = &args.from {
        check_checkpoint_env(path, &args.env)?;
        return Ok(Expert::loaded(record_policy(
            args,
            &QNetwork::load(path)?,
            device,
        )?));
    }
    let (preset, sets) = split_preset(&args.set, "zoo");
    let mut base = DqnConfig::preset(&preset)?;
    base.seed = args.seed;
    let cfg: DqnConfig = apply_overrides(base, &sets)?;
    cfg.validate()?;
    let (mut env, mut eval_env) = (
        crate::tasks::make_with(&args.env, &args.env_set)?,
        crate::tasks::make_with(&args.env, &args.env_set)?,
    );
    let mut csv = metrics_writer(&sibling(&args.out, "metrics.csv"))?;
    let bar = progress(args.quiet, cfg.total_timesteps as u64, "steps");
    let mut io_err = None;
    let out = dqn::train(&cfg, env.as_mut(), eval_env.as_mut(), |row| {
        if let Err(e) = csv
            .serialize(row)
            .and_then(|_| csv.flush().map_err(csv::Error::from))
        {
            io_err.get_or_insert(e);
        }
        bar.set_position(row.step as u64);
        bar.set_message(format!(
            "ε {:.3}  eval {:.1}  {:.0} sps",
            row.epsilon, row.eval_return, row.steps_per_second
        ));
    })?;
    bar.finish_and_clear();
    if let Some(e) = io_err {
        return Err(e).context("writing metrics");
    }
    let target = (args.env == "MountainCar-v0").then_some(-110.0);
    let reached_target = target.and_then(|t| {
        out.log
            .iter()
            .find(|r| r.eval_return >= t)
            .map(|r| (r.step as u64, r.wall_seconds))
    });
    let (vars, mut meta) = out.q_net.checkpoint_entries();
    meta.insert("env_id".into(), args.env.clone());
    meta.insert("dqn_config".into(), serde_json::to_string(&cfg)?);
    let mut extra = serde_json::Map::new();
    extra.insert("dqn_preset".into(), preset.into());
    extra.insert("best_eval_return".into(), out.best_eval_return.into());
    extra.insert("gradient_steps".into(), out.gradient_steps.into());
    Ok(Expert {
        episodes: record_policy(args, &out.q_net, device)?,
        checkpoint: Some((vars, meta)),
        train_wall_seconds: out.wall_seconds,
        train_env_steps: out.env_steps as u64,
        reached_target,
        extra,
    })
}

/// Parallel-worker "A3C+PPO" expert (`src/rl/a3c_ppo.rs`): train, or load `--from`, then
/// record mean-action episodes. Preset `final-qfi` (the default; trained with the sensor
/// reward option `final_factor=1000` unless `--env-set` is given) or `paper` (table D1,
/// eq 33 with C = 10) with `--set preset=paper`; other `--set` keys are [`A3cPpoConfig`]
/// fields (e.g. `--set iterations=500`, `--set steps_per_worker=100` for T = 10).
fn a3c_ppo_expert(args: &ExpertArgs, device: &Device) -> anyhow::Result<Expert> {
    single_threaded_matmuls();
    if let Some(path) = &args.from {
        check_checkpoint_env(path, &args.env)?;
        return Ok(Expert::loaded(record_policy(
            args,
            &GaussianPolicy::load(path)?,
            device,
        )?));
    }
    let (preset, sets) = split_preset(&args.set, "final-qfi");
    let mut base = A3cPpoConfig::preset(&preset)?;
    base.seed = args.seed;
    let cfg: A3cPpoConfig = apply_overrides(base, &sets)?;
    cfg.validate()?;
    let env_set = a3c_env_set(&args.env, &preset, &args.env_set);
    let envs = (0..cfg.workers)
        .map(|_| crate::tasks::make_with(&args.env, &env_set))
        .collect::<Result<Vec<_>, _>>()?;
    let mut eval_env = crate::tasks::make_with(&args.env, &env_set)?;
    let mut csv = metrics_writer(&sibling(&args.out, "metrics.csv"))?;
    let bar = progress(args.quiet, cfg.iterations as u64, "it");
    let mut io_err = None;
    let out = a3c_ppo::train(&cfg, envs, eval_env.as_mut(), |row| {
        if let Err(e) = csv
            .serialize(row)
            .and_then(|_| csv.flush().map_err(csv::Error::from))
        {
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
    let (vars, mut meta) = out.policy.checkpoint_entries();
    meta.insert("env_id".into(), args.env.clone());
    meta.insert("env_set".into(), env_set.join(" "));
    meta.insert("a3c_ppo_preset".into(), preset.clone());
    meta.insert("a3c_ppo_config".into(), serde_json::to_string(&cfg)?);
    let mut extra = serde_json::Map::new();
    extra.insert("a3c_ppo_preset".into(), preset.into());
    extra.insert("train_env_set".into(), env_set.into());
    extra.insert("best_eval_return".into(), out.best_eval_return.into());
    extra.insert("best_eval_final_qfi".into(), out.best_eval_final_qfi.into());
    Ok(Expert {
        episodes: record_policy(args, &out.policy, device)?,
        checkpoint: Some((vars, meta)),
        train_wall_seconds: out.wall_seconds,
        train_env_steps: out.env_steps as u64,
        reached_target: None,
        extra,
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
    let ck_env = ck
        .meta("env_id")
        .with_context(|| path.display().to_string())?;
    if ck_env != env {
        bail!(
            "{}: checkpoint is for `{ck_env}`, not `{env}`",
            path.display()
        );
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
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(len)
    };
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

/// The sensor reward options the A3C+PPO expert trains with: the user's `--env-set`, or
/// `final_factor=1000` for the `final-qfi` preset on a sensor task (see
/// [`A3cPpoConfig::final_qfi`]).
fn a3c_env_set(env: &str, preset: &str, given: &[String]) -> Vec<String> {
    if given.is_empty() && preset == "final-qfi" && crate::tasks::SENSOR_IDS.contains(&env) {
        vec!["final_factor=1000".to_string()]
    } else {
        given.to_vec()
    }
}
