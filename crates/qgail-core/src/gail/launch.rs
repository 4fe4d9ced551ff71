//! One entry point for a training run, shared by every front end (`qgail train`, the
//! Python package's `train`), so that they cannot drift apart.
//!
//! [`prepare`] turns a [`RunRequest`] into a resolved config, its expert pinned in it (the
//! file's absolute path and checksum, recorded first if missing) and a locked run
//! directory, in that order, so that a bad config or expert leaves nothing behind.
//! [`Launch::train`] then runs Algorithm 1 there ([`super::run::train`]) on a thread pool of
//! the config's own `threads`, local to the run: two runs in one process each get the
//! count they asked for.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use super::config::{ConfigError, GailConfig};
use super::expert::{expert_algo, expert_path, ExpertData};
use super::run::{train, Hooks};
use super::run_dir::{read_metrics, MetricsRow, RunDir, Summary, CONFIG};
use super::stop::StopFlag;
use super::trained::pin_expert;
use crate::failure::BadInput;
use crate::presets::{self, find, names};
use crate::rl::experts::ExpertAlgo;

/// Where a run's config comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ConfigSource {
    /// A built-in preset's name (`qgail presets`), or a TOML file: a spec with a `/` or the
    /// `.toml` extension is always a file; a name that is not a preset's is tried as one.
    Named(String),
    /// The library's defaults ([`GailConfig::default`]) under the request's overrides.
    Defaults,
    /// The default configuration of a task without a preset, shaped by its spaces and
    /// demonstrations ([`super::adapt`]), under the request's overrides (which name the
    /// demonstrations' file as `expert`).
    Adapted(String),
}

impl Default for ConfigSource {
    /// The preset `qgail train` runs without `--config`.
    fn default() -> Self {
        Self::Named(presets::DEFAULT.to_string())
    }
}

/// Which run directory a request trains in.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RunTarget {
    /// A new directory `<env>__<algo>__seed<seed>__<time>` under this parent.
    NewUnder(PathBuf),
    /// Exactly this directory: a finished run of the same config there is reported and
    /// left alone, an interrupted one resumed, an empty or missing directory starts the
    /// run, and a run of another config is an error (`qgail reproduce` uses this).
    Fixed(PathBuf),
    /// Continue the run in this directory from its last checkpoint, with its saved config.
    Resume(PathBuf),
}

impl Default for RunTarget {
    fn default() -> Self {
        Self::NewUnder(PathBuf::from("runs"))
    }
}

/// What to train, as every front end states it.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RunRequest {
    /// The config (default: the default preset).
    pub config: ConfigSource,
    /// `key=value` overrides of config keys, applied in order.
    pub sets: Vec<String>,
    /// Overrides the config's `seed`.
    pub seed: Option<u64>,
    /// The experts cache (default: `$QGAIL_EXPERTS`, else the user data directory's
    /// `qgail/experts`; see [`super::expert::experts_dir`]).
    pub experts_dir: Option<PathBuf>,
    /// The run directory.
    pub target: RunTarget,
    /// Also write TensorBoard event files, into a subdirectory of this directory named as
    /// the run directory (so `tensorboard --logdir` on it shows every run apart). Not part
    /// of the config: it changes no result.
    pub tensorboard: Option<PathBuf>,
}

/// What a front end is told while a request is prepared and trained (training calls it
/// from the run's thread pool, hence `Send`).
#[derive(Debug)]
pub enum Event<'a> {
    /// The expert file is missing and is recorded now (once; later runs reuse it).
    RecordingExpert {
        env: &'a str,
        algo: ExpertAlgo,
        seed: u64,
        path: &'a Path,
    },
    /// Progress of that recording: position, length (0 when unknown) and a message.
    ExpertProgress {
        position: u64,
        length: u64,
        message: &'a str,
    },
    /// An iteration of Algorithm 1 finished; its `metrics.csv` row.
    Iteration(&'a MetricsRow),
}

/// A prepared request.
pub enum Prepared {
    /// [`RunTarget::Fixed`] holds a finished run of this config: nothing to train.
    Finished { run: RunDir, summary: Box<Summary> },
    /// Ready to train.
    Ready(Box<Launch>),
}

/// A run ready to train: its resolved config (expert pinned), the expert's pairs and the
/// run directory, locked by this process, its `config.toml` written.
pub struct Launch {
    pub cfg: GailConfig,
    pub expert: ExpertData,
    pub run: RunDir,
    /// Whether training continues from the directory's checkpoint.
    pub resume: bool,
    /// Stops the run between iterations when set from anywhere ([`super::stop`]).
    pub stop: StopFlag,
    /// Where the run's TensorBoard event files go (none: not written).
    pub tensorboard: Option<PathBuf>,
    /// A new run starts from these weights (policy, value network, discriminator) instead
    /// of its initialisation ([`super::finetune`]); ignored when resuming.
    pub init: Option<crate::nn::Checkpoint>,
}

/// The config `spec` names with `sets` applied (see [`ConfigSource::Named`]).
pub fn named_config(spec: &str, sets: &[String]) -> Result<GailConfig> {
    let as_name = !spec.contains(['/', '\\']) && !spec.ends_with(".toml");
    if as_name {
        if let Some(p) = find(spec) {
            return Ok(GailConfig::from_toml_str(
                p.text,
                &format!("preset {spec}"),
                sets,
            )?);
        }
        if !Path::new(spec).is_file() {
            bail!(BadInput(format!(
                "config {spec}: no preset of that name (presets: {}) and no such file",
                names().join(", ")
            )));
        }
    }
    match GailConfig::load(spec, sets) {
        Err(ConfigError::Read { path, reason }) => {
            let stem = Path::new(spec).file_stem().and_then(|s| s.to_str());
            let reason = match stem.and_then(find) {
                Some(p) => format!("{reason} (the built-in preset is named `{}`)", p.name),
                None => reason,
            };
            Err(ConfigError::Read { path, reason }.into())
        }
        other => Ok(other?),
    }
}

/// Resolve `req`: the config, then the expert (recorded if missing, `on_event` sees it),
/// and only then the run directory. See the module docs.
pub fn prepare(req: &RunRequest, on_event: &mut dyn FnMut(Event)) -> Result<Prepared> {
    crate::limits::check_rayon_env()?;
    let (mut cfg, mut existing) = match &req.target {
        RunTarget::Resume(dir) => {
            if !req.sets.is_empty() || req.seed.is_some() {
                bail!(BadInput::new("resuming continues a run with its saved config; overrides and a seed are not allowed with it"));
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
        RunTarget::NewUnder(_) | RunTarget::Fixed(_) => {
            let mut cfg = match &req.config {
                ConfigSource::Named(spec) => named_config(spec, &req.sets)?,
                ConfigSource::Defaults => GailConfig::from_toml_str("", "<defaults>", &req.sets)?,
                ConfigSource::Adapted(env) => super::adapt::adapted_config(env, &req.sets)?,
            };
            if let Some(seed) = req.seed {
                if seed > super::config::MAX_SEED {
                    bail!(BadInput(format!(
                        "seed {seed} is above the largest seed {} (a config stores it as a 64-bit signed integer)",
                        super::config::MAX_SEED
                    )));
                }
                cfg.seed = seed;
            }
            (cfg, None)
        }
    };
    if let RunTarget::NewUnder(parent) = &req.target {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("cannot create the output directory {}", parent.display()))?;
        crate::output::check_writable_dir(parent)
            .with_context(|| format!("output directory {}", parent.display()))?;
    }
    // The expert comes before a fixed directory's comparison of configs, as a run's config
    // names its expert file and checksum.
    let dir = req.experts_dir.as_deref();
    let path = expert_path(&cfg, dir)?;
    if !path.is_file() && cfg.expert_checksum.is_empty() {
        on_event(Event::RecordingExpert {
            env: &cfg.env,
            algo: expert_algo(&cfg),
            seed: cfg.expert_seed,
            path: &path,
        });
    }
    let mut progress = |position, length, message: &str| {
        on_event(Event::ExpertProgress {
            position,
            length,
            message,
        })
    };
    let (expert, _) = pin_expert(&mut cfg, dir, &mut progress)?;
    if let (None, RunTarget::Fixed(dir)) = (&existing, &req.target) {
        existing = match fixed_run_dir(dir, &cfg)? {
            FixedRun::Finished(run, summary) => return Ok(Prepared::Finished { run, summary }),
            FixedRun::Open(run) => Some(run),
        };
    }
    let resume = existing.as_ref().is_some_and(RunDir::has_checkpoint);
    let run = match (existing, &req.target) {
        (Some(run), _) => run,
        (None, RunTarget::NewUnder(parent)) => {
            let run = RunDir::create(parent, &cfg.env, cfg.algo.name(), cfg.seed)?;
            run.write_config(&cfg)?;
            run
        }
        (None, _) => unreachable!("resume and fixed targets open their directory above"),
    };
    Ok(Prepared::Ready(Box::new(Launch {
        cfg,
        expert,
        resume,
        stop: StopFlag::new(),
        tensorboard: req
            .tensorboard
            .as_ref()
            .map(|d| d.join(run.path.file_name().unwrap_or_default())),
        run,
        init: None,
    })))
}

impl Launch {
    /// Train the run to its end (or its target, with `stop_at_target`); writes its summary
    /// and returns it with the run directory, still locked by this process.
    pub fn train(self, on_event: &mut (dyn FnMut(Event) + Send)) -> Result<(RunDir, Summary)> {
        let Self {
            cfg,
            expert,
            run,
            resume,
            stop,
            tensorboard,
            init,
        } = self;
        let mut on_row = |r: &MetricsRow| on_event(Event::Iteration(r));
        let go = || {
            let hooks = Hooks {
                on_row: &mut on_row,
                stop: &stop,
                tensorboard: tensorboard.as_deref(),
                init: init.as_ref(),
            };
            train(&cfg, expert.pairs, &run, resume, hooks)
        };
        // The whole run executes on a worker of its own pool (`threads = 0`: as many as
        // rayon's global pool has). A parallel loop entered from outside a pool hands its
        // work to a worker and sleeps until it is done, two context switches per loop, which
        // cost several per cent of a one-thread run.
        let threads = match cfg.threads {
            0 => rayon::current_num_threads(),
            n => n,
        };
        let summary = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .with_context(|| format!("cannot start {threads} worker threads"))?
            .install(go)?;
        Ok((run, summary))
    }
}

/// [`prepare`] and [`Launch::train`] in one call: the run directory's path and the summary.
pub fn run(
    req: &RunRequest,
    on_event: &mut (dyn FnMut(Event) + Send),
) -> Result<(PathBuf, Summary)> {
    run_stoppable(req, on_event, &StopFlag::new())
}

/// [`run`] that `stop` can end between iterations ([`super::stop`]).
pub fn run_stoppable(
    req: &RunRequest,
    on_event: &mut (dyn FnMut(Event) + Send),
    stop: &StopFlag,
) -> Result<(PathBuf, Summary)> {
    match prepare(req, on_event)? {
        Prepared::Finished { run, summary } => Ok((run.path, *summary)),
        Prepared::Ready(mut launch) => {
            launch.stop = stop.clone();
            let (run, summary) = (*launch).train(on_event)?;
            Ok((run.path, summary))
        }
    }
}

/// What a fixed run directory holds for a config.
enum FixedRun {
    /// A finished run of this config.
    Finished(RunDir, Box<Summary>),
    /// An interrupted run of this config (resumed when it has a checkpoint), or a new one
    /// with its config written.
    Open(RunDir),
}

/// Look into `dir` for `cfg` (see [`RunTarget::Fixed`]); another config there is an error.
fn fixed_run_dir(dir: &Path, cfg: &GailConfig) -> Result<FixedRun> {
    let run = RunDir::at(dir.to_path_buf());
    if run.file(CONFIG).is_file() {
        run.lock()?;
        let old = run.read_config()?;
        if old != *cfg {
            bail!(
                "{} holds a run of another config; remove it or choose another run directory",
                dir.display()
            );
        }
        if let Ok(s) = run.read_summary() {
            if s.iterations == cfg.iterations || cfg.stop_at_target || s.stopped_at_budget {
                let rows = read_metrics(&run).map_or(0, |(_, rows)| rows.len());
                if rows != s.iterations {
                    bail!(
                        "{}: summary.json reports {} iterations but metrics.csv has {rows} rows; the run is damaged: remove it and train it again",
                        dir.display(),
                        s.iterations
                    );
                }
                return Ok(FixedRun::Finished(run, Box::new(s)));
            }
        }
        if run.has_checkpoint() {
            return Ok(FixedRun::Open(run));
        }
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    run.write_config(cfg)?;
    Ok(FixedRun::Open(run))
}
