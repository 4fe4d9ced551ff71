//! The `qgail` command line. Each subcommand lives in its own file with its own
//! documented argument struct; this file only dispatches.

/// `println!` that returns an error naming stdout instead of panicking when stdout cannot be
/// written (a full disk, a closed descriptor). A closed pipe (`qgail … | head -1`) ends the
/// process quietly, as it ends `cat`: `main` restores the default SIGPIPE action.
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($t)*)
            .map_err(|e| anyhow::anyhow!("cannot write to stdout: {e}"))
    }};
}

/// An error for a flag given a value it cannot take ([`qgail_core::failure::BadInput`],
/// exit code 2).
macro_rules! usage {
    ($($t:tt)*) => {
        anyhow::Error::new(qgail_core::failure::BadInput(format!($($t)*)))
    };
}

pub mod circuit;
pub mod completions;
pub mod env;
pub mod eval;
pub mod expert;
pub mod finetune;
pub mod policy;
pub mod presets;
mod progress;
pub mod reproduce;
mod scaling;
pub mod sensor;
mod sensor_mp;
mod sensor_scaling;
pub mod train;
pub mod transfer;

use clap::{CommandFactory, Parser, Subcommand};

/// The exit codes, as `qgail --help` lists them.
const EXIT_CODES: &str = "\
Exit codes:
  0  success
  1  a failure while running: a file that cannot be read or written, a missing or damaged
     run, expert or checkpoint, a lock held by another process
  2  a usage or config error: an unknown flag or a bad value, a config that cannot be read
     or has a bad key or value, an input that fails its checks (nothing was run)
  3  training diverged (a loss or parameter became NaN or infinite; the last good checkpoint
     is kept)";

/// The exit code of an error: 2 for bad input, 1 for a failure while running, 3 for a run
/// that diverged ([`EXIT_CODES`]); told by the error's type ([`qgail_core::failure`]).
pub fn exit_code(err: &anyhow::Error) -> i32 {
    use qgail_core::failure::{classify, Failure};
    match classify(err) {
        Failure::Runtime => 1,
        Failure::Usage => 2,
        Failure::Diverged => 3,
    }
}

/// qgail: quantum generative adversarial imitation learning.
#[derive(Debug, Parser)]
#[command(name = "qgail", version, about, after_help = EXIT_CODES)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Evaluate a variational quantum circuit and its gradients, export OpenQASM.
    #[command(subcommand)]
    Circuit(circuit::CircuitCmd),
    /// Classic-control environments: replay action sequences for checking against Gymnasium.
    #[command(subcommand)]
    Env(env::EnvCmd),
    /// Quantum sensor: GRAPE optimum and QFI of a control sequence.
    #[command(subcommand)]
    Sensor(sensor::SensorCmd),
    /// Train an expert (PPO, DQN, parallel-worker PPO or GRAPE) and record demonstrations.
    Expert(expert::ExpertArgs),
    /// Train QGAIL or classical GAIL from a preset.
    Train(train::TrainArgs),
    /// Fine-tune a trained quantum run on a simulated noisy device, into a new run
    /// directory that records its parent.
    Finetune(finetune::FinetuneArgs),
    /// List the built-in presets (task, algorithm, the paper's and the measured result),
    /// or print one with `presets show NAME`.
    Presets(presets::PresetsArgs),
    /// Evaluate a trained run's checkpoint.
    Eval(eval::EvalArgs),
    /// A trained quantum policy exported as OpenQASM 2.0.
    #[command(subcommand)]
    Policy(policy::PolicyCmd),
    /// Robustness of a trained quantum policy against noise and shots (PNG and CSV).
    NoiseStudy(policy::NoiseStudyArgs),
    /// Reproduce the paper's figures 3–5 and its claims (results.md) under a fixed protocol.
    // Boxed: its flags make it the largest variant by far.
    Reproduce(Box<reproduce::ReproduceArgs>),
    /// Print figure 5's table: policy parameters of QGAIL and GAIL per task.
    Params(reproduce::ParamsArgs),
    /// Benchmarks: simulator and environment throughput.
    #[command(subcommand)]
    Bench(BenchCmd),
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell).
    Completions(completions::CompletionsArgs),
}

#[derive(Debug, Subcommand)]
pub enum BenchCmd {
    /// Forward and forward+VJP samples per second of the CartPole policy circuit.
    Circuit(circuit::BenchArgs),
    /// Environment steps per second, single and vectorised.
    Env(env::BenchArgs),
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    // Before anything starts rayon's global pool.
    qgail_core::limits::check_rayon_env()?;
    match cli.command {
        Command::Circuit(cmd) => circuit::run(cmd),
        Command::Env(cmd) => env::run(cmd),
        Command::Sensor(cmd) => sensor::run(cmd),
        Command::Expert(args) => expert::run(args),
        Command::Train(args) => train::run(args),
        Command::Finetune(args) => finetune::run(args),
        Command::Presets(args) => presets::run(args),
        Command::Eval(args) => eval::eval(args),
        Command::Policy(cmd) => policy::run(cmd),
        Command::NoiseStudy(args) => policy::noise_study(args),
        Command::Reproduce(args) => {
            let command = std::env::args().collect::<Vec<_>>().join(" ");
            reproduce::run(*args, command)
        }
        Command::Params(args) => reproduce::params(args),
        Command::Bench(BenchCmd::Circuit(args)) => circuit::bench(args),
        Command::Bench(BenchCmd::Env(args)) => env::bench(args),
        Command::Completions(args) => completions::run(args, Cli::command()),
    }
}

/// A clap parser for one of the library's enums (the library has no command-line
/// dependency): the names `name` gives every value of `all` are the accepted words, listed
/// in `--help` and completions.
fn named<T: Clone + Send + Sync + 'static>(
    all: &'static [T],
    name: fn(&T) -> &'static str,
) -> impl clap::builder::TypedValueParser<Value = T> {
    use clap::builder::TypedValueParser as _;
    let names: Vec<&'static str> = all.iter().map(name).collect();
    clap::builder::PossibleValuesParser::new(names).map(move |s| {
        all.iter()
            .find(|t| name(t) == s)
            .cloned()
            .expect("the parser accepts only listed names")
    })
}

pub use qgail_core::gail::config::MAX_SEED;

/// A `--seed` value: an integer in `0..=MAX_SEED`.
fn parse_seed(s: &str) -> std::result::Result<u64, String> {
    let v: u64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a seed (an integer in 0..={MAX_SEED})"))?;
    if v > MAX_SEED {
        return Err(format!(
            "{v} is above the largest seed {MAX_SEED} (seeds are stored as 64-bit signed integers)"
        ));
    }
    Ok(v)
}
