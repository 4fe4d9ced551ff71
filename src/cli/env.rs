//! `qgail env …` (replay, list) and `qgail bench env`.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::{Args, Subcommand};
use rand::Rng as _;
use serde::Serialize;

use qgail_core::envs::{self, replay::replay_cases, Action, Space, CLASSIC_IDS};

#[derive(Debug, Subcommand)]
pub enum EnvCmd {
    /// Replay action sequences from given internal states (to check against Gymnasium).
    ///
    /// CASES is a JSON array of {"env": "CartPole-v1", "state": [...], "actions": [...]};
    /// the state is CartPole [x, x_dot, theta, theta_dot], MountainCar [position, velocity]
    /// or Acrobot [theta1, theta2, dtheta1, dtheta2], and the step counter starts at 0.
    /// OUT is the same array with observations, rewards, terminated, truncated (one entry
    /// per step, stopping after the first step that terminates or truncates) and
    /// final_state added.
    Replay(ReplayArgs),
    /// List the environment ids with their spaces and time limits.
    List,
}

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// JSON file of cases to replay.
    #[arg(long, value_name = "CASES.json")]
    pub input: PathBuf,
    /// Where to write the cases with their trajectories: a file is replaced atomically, a
    /// FIFO or `/dev/stdout` receives the bytes, a symbolic link is written through.
    #[arg(long, value_name = "OUT.json")]
    pub output: PathBuf,
    /// Indent the output JSON.
    #[arg(long)]
    pub pretty: bool,
}

pub fn run(cmd: EnvCmd) -> anyhow::Result<()> {
    match cmd {
        EnvCmd::Replay(args) => replay(args),
        EnvCmd::List => {
            for id in CLASSIC_IDS {
                let env = envs::make(id)?;
                out!(
                    "{id:16} observations {}, actions {}, time limit {} steps",
                    describe(&env.observation_space()),
                    describe(&env.action_space()),
                    time_limit(id)
                )?;
            }
            Ok(())
        }
    }
}

fn time_limit(id: &str) -> usize {
    match id {
        "CartPole-v1" => envs::cartpole::MAX_EPISODE_STEPS,
        "MountainCar-v0" => envs::mountain_car::MAX_EPISODE_STEPS,
        _ => envs::acrobot::MAX_EPISODE_STEPS,
    }
}

fn describe(space: &Space) -> String {
    match space {
        Space::Discrete { n } => format!("Discrete({n})"),
        Space::Box { low, high } => {
            let b: Vec<String> = low
                .iter()
                .zip(high)
                .map(|(l, h)| format!("[{l:.4}, {h:.4}]"))
                .collect();
            format!("Box({}: {})", low.len(), b.join(" "))
        }
    }
}

/// Memory a parsed JSON value takes per byte of its text, at most (a one-digit number in
/// an array is 2 bytes of text and a 32-byte `serde_json::Value`).
const JSON_BYTES_PER_BYTE: usize = 16;

fn replay(args: ReplayArgs) -> anyhow::Result<()> {
    qgail_core::output::check("--output", &args.output, None)?;
    let size = std::fs::metadata(&args.input)
        .with_context(|| format!("cannot read --input {}", args.input.display()))?
        .len();
    qgail_core::limits::check_alloc("--input's size in bytes", size as f64, JSON_BYTES_PER_BYTE)
        .with_context(|| format!("--input {}", args.input.display()))?;
    let text = std::fs::read_to_string(&args.input)
        .with_context(|| format!("cannot read --input {}", args.input.display()))?;
    let cases: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
        let hint = if ["NaN", "Infinity"].iter().any(|t| text.contains(t)) {
            " (JSON has no NaN or Infinity; every state component must be a finite number)"
        } else {
            ""
        };
        usage!(
            "--input {} is not valid JSON{hint}: {e}",
            args.input.display()
        )
    })?;
    let out = replay_cases(&cases).with_context(|| format!("--input {}", args.input.display()))?;
    let steps: usize = out
        .as_array()
        .map(|a| {
            a.iter()
                .map(|c| c["rewards"].as_array().map_or(0, Vec::len))
                .sum()
        })
        .unwrap_or(0);
    let json = if args.pretty {
        serde_json::to_string_pretty(&out)?
    } else {
        serde_json::to_string(&out)?
    };
    qgail_core::output::write_file(&args.output, (json + "\n").as_bytes())?;
    eprintln!(
        "replayed {} cases ({steps} steps) into {}",
        out.as_array().map_or(0, Vec::len),
        args.output.display()
    );
    Ok(())
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Environment ids to measure (comma-separated).
    #[arg(long, value_delimiter = ',', default_values_t = CLASSIC_IDS.map(String::from))]
    pub envs: Vec<String>,
    /// Environment steps per measurement (in total over all copies when vectorised).
    #[arg(long, default_value_t = 200_000)]
    pub steps: usize,
    /// Copies in the vectorised measurements.
    #[arg(long, default_value_t = 16)]
    pub num_envs: usize,
    /// Measurements per configuration; the median is reported.
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// Rayon threads for the parallel vectorised measurement (0: rayon's default).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Seed for the uniformly random actions and the resets.
    #[arg(long, default_value_t = 0, value_parser = super::parse_seed)]
    pub seed: u64,
    /// Print the results as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// One benchmark configuration's result.
#[derive(Debug, Serialize)]
pub struct BenchResult {
    pub env: String,
    /// `single`, `vec-serial` or `vec-parallel`.
    pub mode: String,
    pub num_envs: usize,
    /// Median over the repeats.
    pub steps_per_sec: f64,
    pub runs: Vec<f64>,
}

#[derive(Debug, Serialize)]
struct BenchReport {
    tool: &'static str,
    steps: usize,
    repeats: usize,
    threads: usize,
    seed: u64,
    results: Vec<BenchResult>,
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let m = s.len() / 2;
    if s.len() % 2 == 1 {
        s[m]
    } else {
        0.5 * (s[m - 1] + s[m])
    }
}

fn random_actions(n: usize, count: usize, rng: &mut qgail_core::rng::Rng) -> Vec<Action> {
    (0..count)
        .map(|_| Action::Discrete(rng.random_range(0..n)))
        .collect()
}

/// Steps per second of one environment, resetting when an episode ends.
fn bench_single(id: &str, args: &BenchArgs) -> anyhow::Result<f64> {
    let mut env = envs::make(id)?;
    let Space::Discrete { n } = env.action_space() else {
        return Err(usage!("{id}: only discrete actions are benchmarked"));
    };
    let actions = random_actions(n, args.steps, &mut qgail_core::rng::stream(args.seed, 0));
    env.reset(Some(args.seed))?;
    let start = Instant::now();
    for a in &actions {
        let step = env.step(a)?;
        if step.terminated || step.truncated {
            env.reset(None)?;
        }
        black_box(&step);
    }
    Ok(args.steps as f64 / start.elapsed().as_secs_f64())
}

/// Environment steps per second (all copies together) of a vectorised environment.
fn bench_vec(id: &str, args: &BenchArgs, parallel: bool) -> anyhow::Result<f64> {
    let mut venv = qgail_core::tasks::make_vec(id, args.num_envs)?.with_parallel(parallel);
    let Space::Discrete { n } = venv.action_space() else {
        return Err(usage!("{id}: only discrete actions are benchmarked"));
    };
    let iterations = (args.steps / args.num_envs).max(1);
    let mut rng = qgail_core::rng::stream(args.seed, 1);
    let rows: Vec<Vec<Action>> = (0..iterations)
        .map(|_| random_actions(n, args.num_envs, &mut rng))
        .collect();
    venv.reset(args.seed)?;
    let start = Instant::now();
    for row in &rows {
        black_box(venv.step(row)?);
    }
    Ok((iterations * args.num_envs) as f64 / start.elapsed().as_secs_f64())
}

pub fn bench(args: BenchArgs) -> anyhow::Result<()> {
    if args.steps == 0 || args.repeats == 0 || args.num_envs == 0 {
        return Err(usage!(
            "--steps, --repeats and --num-envs must be at least 1"
        ));
    }
    // The actions of a measurement are drawn before it starts.
    let action = std::mem::size_of::<Action>();
    qgail_core::limits::check_alloc("--steps", args.steps as f64, action)?;
    // 4 KiB per copy: a generous bound on one environment's state, RNG and buffers.
    qgail_core::limits::check_alloc("--num-envs", args.num_envs as f64, 4096)?;
    qgail_core::limits::check_alloc("--repeats", args.repeats as f64, 8)?;
    qgail_core::limits::check_threads("--threads", args.threads)?;
    for id in &args.envs {
        envs::make(id)?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()?;
    let modes = ["single", "vec-serial", "vec-parallel"];
    let bar = indicatif::ProgressBar::new((args.envs.len() * modes.len() * args.repeats) as u64);
    let mut results = Vec::new();
    for id in &args.envs {
        for mode in modes {
            let mut runs = Vec::with_capacity(args.repeats);
            for _ in 0..args.repeats {
                runs.push(match mode {
                    "single" => bench_single(id, &args)?,
                    "vec-serial" => bench_vec(id, &args, false)?,
                    _ => pool.install(|| bench_vec(id, &args, true))?,
                });
                bar.inc(1);
            }
            let num_envs = if mode == "single" { 1 } else { args.num_envs };
            results.push(BenchResult {
                env: id.clone(),
                mode: mode.to_string(),
                num_envs,
                steps_per_sec: median(&runs),
                runs,
            });
        }
    }
    bar.finish_and_clear();
    let report = BenchReport {
        tool: "qgail",
        steps: args.steps,
        repeats: args.repeats,
        threads: pool.current_num_threads(),
        seed: args.seed,
        results,
    };
    if args.json {
        out!("{}", serde_json::to_string_pretty(&report)?)?;
        return Ok(());
    }
    out!(
        "{} steps per measurement, median of {} (rayon threads for vec-parallel: {})",
        report.steps,
        report.repeats,
        report.threads
    )?;
    out!(
        "{:16} {:13} {:>6} {:>14} {:>14} {:>14}",
        "env",
        "mode",
        "copies",
        "steps/s",
        "min",
        "max"
    )?;
    for r in &report.results {
        let (lo, hi) = r.runs.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
        out!(
            "{:16} {:13} {:>6} {:>14.0} {:>14.0} {:>14.0}",
            r.env,
            r.mode,
            r.num_envs,
            r.steps_per_sec,
            lo,
            hi
        )?;
    }
    Ok(())
}
