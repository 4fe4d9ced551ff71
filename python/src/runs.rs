//! Training, trained runs and expert files: the ONLY file of the extension that calls into
//! qgail's training library (`qgail_core::gail`, `qgail_core::rl`), so a change of that API is ported
//! here alone. Everything crosses to Python as plain values (JSON text, vectors), which the
//! Python side (`qgail/runs.py`, `qgail/experts.py`) turns into dicts and arrays.

use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

use pyo3::exceptions::PyRuntimeError;

use candle_core::Device;
use numpy::PyUntypedArrayMethods;
use pyo3::prelude::*;
use pyo3::types::PyAny;
use qgail_core::envs::{Action, Space};
use qgail_core::gail::config::GailConfig;
use qgail_core::gail::launch::{self, ConfigSource, Event, RunRequest, RunTarget};
use qgail_core::gail::quantum_run::QuantumRun;
use qgail_core::gail::run::evaluate_seeded;
use qgail_core::gail::run_dir::{read_metrics, RunDir};
use qgail_core::gail::stop::{StopFlag, StopKind};
use qgail_core::gail::trained::{final_eval_seed, TrainedRun};
use qgail_core::policy::Policy;
use qgail_core::rl::demos::{DemoActions, Demonstrations};
use qgail_core::rng::stream;

use crate::arrays::{f64_array, slice, to_numpy, F64Array};
use crate::errors::{cli_error, guard, value_error};

/// `qgail train` as a function: the library's one entry point
/// ([`qgail_core::gail::launch`]) on the same request the command line builds. `config`: a
/// preset's name or a TOML file, `None` for the library defaults under `sets`, or, with
/// `adapted`, the default configuration of that (registered) task
/// ([`qgail_core::gail::adapt`]); the run directory is `resume` (continue it), else
/// `run_dir` (exactly there), else a new one under `out_dir`. `on_row(json)` is called with
/// every iteration's metrics row; when it returns `False` the run stops early
/// ([`qgail_core::gail::stop`]), when it raises the run is interrupted and the exception
/// re-raised. Ctrl-C interrupts the run after its current iteration (checkpoint saved) and
/// raises `KeyboardInterrupt`. Returns `(summary JSON, run directory)`.
#[pyfunction]
#[pyo3(signature = (config, sets, out_dir, seed = None, progress = false, experts_dir = None,
    run_dir = None, resume = None, adapted = None, on_row = None, log_dir = None))]
#[allow(clippy::too_many_arguments)]
pub fn train(
    py: Python<'_>,
    config: Option<String>,
    sets: Vec<String>,
    out_dir: PathBuf,
    seed: Option<u64>,
    progress: bool,
    experts_dir: Option<PathBuf>,
    run_dir: Option<PathBuf>,
    resume: Option<PathBuf>,
    adapted: Option<String>,
    on_row: Option<Py<PyAny>>,
    log_dir: Option<PathBuf>,
) -> PyResult<(String, String)> {
    let target = match (resume, run_dir) {
        (Some(dir), _) => RunTarget::Resume(dir),
        (None, Some(dir)) => RunTarget::Fixed(dir),
        (None, None) => RunTarget::NewUnder(out_dir),
    };
    let config = match (adapted, config) {
        (Some(env), _) => ConfigSource::Adapted(env),
        (None, Some(spec)) => ConfigSource::Named(spec),
        (None, None) => ConfigSource::Defaults,
    };
    let req = RunRequest {
        config,
        sets,
        seed,
        experts_dir,
        target,
        tensorboard: log_dir,
    };
    let stop = StopFlag::new();
    // An exception the callback raised, re-raised once the run has stopped.
    let raised: Mutex<Option<PyErr>> = Mutex::new(None);
    let run = || {
        guard(|| {
            let mut on_event = |e: Event| {
                let Event::Iteration(r) = e else { return };
                if progress {
                    eprintln!(
                        "iteration {}: eval {:.2} train {:.2}",
                        r.iteration, r.eval_return, r.train_return
                    );
                }
                let Some(cb) = &on_row else { return };
                let Ok(json) = serde_json::to_string(r) else {
                    return;
                };
                Python::attach(|py| match cb.call1(py, (json,)) {
                    Ok(v) if v.bind(py).is_truthy().unwrap_or(true) => {}
                    Ok(_) => stop.request(StopKind::Early),
                    Err(err) => {
                        stop.request(StopKind::Interrupt);
                        *raised.lock().unwrap_or_else(|p| p.into_inner()) = Some(err);
                    }
                });
            };
            let (dir, summary) =
                launch::run_stoppable(&req, &mut on_event, &stop).map_err(cli_error)?;
            let json = serde_json::to_string(&summary).map_err(value_error)?;
            Ok((json, dir.to_string_lossy().into_owned()))
        })
    };
    // The run goes on a thread of its own while this one, the interpreter's, waits with the
    // GIL released and looks for Ctrl-C: Python runs its signal handlers on the main thread
    // only, so a run on this thread would not see one until it ended.
    let mut interrupted: Option<PyErr> = None;
    let out = std::thread::scope(|scope| {
        let handle = scope.spawn(run);
        while !handle.is_finished() {
            py.detach(|| std::thread::sleep(std::time::Duration::from_millis(50)));
            if let Err(e) = py.check_signals() {
                stop.request(StopKind::Interrupt);
                interrupted.get_or_insert(e);
            }
        }
        handle.join()
    });
    let out = match out {
        Ok(r) => r,
        Err(_) => Err(PyRuntimeError::new_err(
            "internal error in qgail: the training thread panicked",
        )),
    };
    if let Some(err) = raised.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(err);
    }
    // Ctrl-C during the call raises KeyboardInterrupt, even when the run had already ended
    // by the time it was seen (its checkpoint and summary are on disk either way).
    match interrupted {
        Some(e) => Err(e),
        None => out,
    }
}

/// `qgail finetune` as a function: the library's [`qgail_core::gail::finetune::finetune`]
/// on the request the command line builds (`noise_method` `None`: parameter shift with
/// shots or trajectories, the exact density-matrix gradient otherwise); `sets` are
/// `--set key=value` overrides of the fine-tuning config. Returns `(summary JSON, new run
/// directory)`.
#[pyfunction]
#[pyo3(signature = (run, noise, shots = 0, noise_method = None, trajectories = 0,
    iterations = qgail_core::gail::finetune::DEFAULT_ITERATIONS, out = None, experts_dir = None,
    sets = Vec::new()))]
#[allow(clippy::too_many_arguments)]
pub fn finetune(
    py: Python<'_>,
    run: PathBuf,
    noise: String,
    shots: u64,
    noise_method: Option<String>,
    trajectories: u64,
    iterations: usize,
    out: Option<PathBuf>,
    experts_dir: Option<PathBuf>,
    sets: Vec<String>,
) -> PyResult<(String, String)> {
    use qgail_core::gail::config::NoiseMethod;
    use qgail_core::gail::finetune::{self, FinetuneRequest};
    let noise_method = match noise_method.as_deref() {
        None if shots > 0 || trajectories > 0 => NoiseMethod::ParameterShift,
        None | Some("density-matrix") => NoiseMethod::DensityMatrix,
        Some("parameter-shift") => NoiseMethod::ParameterShift,
        Some(other) => {
            return Err(value_error(format!(
                "noise_method {other:?}: expected \"density-matrix\" or \"parameter-shift\""
            )))
        }
    };
    let req = FinetuneRequest {
        parent: run,
        noise,
        noise_method,
        shots,
        trajectories,
        iterations,
        out,
        experts_dir,
        sets,
    };
    py.detach(|| {
        guard(|| {
            let (dir, summary) = finetune::finetune(&req, &mut |_| {}).map_err(cli_error)?;
            let json = serde_json::to_string(&summary).map_err(value_error)?;
            Ok((json, dir.to_string_lossy().into_owned()))
        })
    })
}

/// A trained run loaded from its directory: config, summary, metrics and the policy.
#[pyclass(module = "qgail._native", name = "NativeRun", frozen)]
pub struct NativeRun {
    dir: RunDir,
    cfg: GailConfig,
    policy: Box<dyn Policy>,
    obs_dim: usize,
    action: Space,
    /// The run as its quantum policy's parts, opened by the first `to_qasm`.
    quantum: OnceLock<QuantumRun>,
}

#[pymethods]
impl NativeRun {
    /// Open `path` and rebuild its policy from `checkpoint.safetensors`, as `qgail eval`.
    #[new]
    fn new(path: PathBuf) -> PyResult<Self> {
        guard(|| {
            let load = || -> anyhow::Result<NativeRun> {
                let TrainedRun {
                    dir, cfg, policy, ..
                } = TrainedRun::open(&path)?;
                let task = qgail_core::tasks::task(&cfg.env)?;
                let (obs_dim, action) = (task.observation_space().dim(), task.action_space());
                Ok(NativeRun {
                    dir,
                    cfg,
                    policy,
                    obs_dim,
                    action,
                    quantum: OnceLock::new(),
                })
            };
            load().map_err(cli_error)
        })
    }

    #[getter]
    fn path(&self) -> String {
        self.dir.path.to_string_lossy().into_owned()
    }
    #[getter]
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    /// The resolved configuration as JSON text.
    fn config_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.cfg).map_err(value_error)
    }
    /// `summary.json` as JSON text.
    fn summary_json(&self) -> PyResult<String> {
        let s = self.dir.read_summary().map_err(cli_error)?;
        serde_json::to_string(&s).map_err(value_error)
    }
    /// `metrics.csv`: column names and rows.
    fn metrics(&self) -> PyResult<(Vec<String>, Vec<Vec<f64>>)> {
        read_metrics(&self.dir).map_err(cli_error)
    }

    /// The most likely action for each row of `obs` `[B, obs_dim]`: `[B]` integers for a
    /// discrete task, `[B, act_dim]` floats for the sensor.
    fn act<'py>(&self, py: Python<'py>, obs: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let a = f64_array(obs, "obs", 2)?;
        if a.shape()[1] != self.obs_dim {
            return Err(value_error(format!(
                "obs: expected rows of {} values, got shape {:?}",
                self.obs_dim,
                a.shape()
            )));
        }
        let (x, b) = (slice(&a)?, a.shape()[0]);
        if b == 0 {
            return Err(value_error(
                "obs: expected at least one row, got shape (0, …)",
            ));
        }
        let actions = py.detach(|| {
            guard(|| {
                let rows: Vec<f32> = x.iter().map(|&v| v as f32).collect();
                let t = candle_core::Tensor::from_vec(rows, (b, self.obs_dim), &Device::Cpu)
                    .map_err(value_error)?;
                let d = self.policy.dist(&t).map_err(value_error)?;
                d.mode().map_err(value_error)
            })
        })?;
        match &self.action {
            Space::Discrete { .. } => {
                let v: Vec<i64> = actions
                    .iter()
                    .map(|a| match a {
                        Action::Discrete(i) => *i as i64,
                        Action::Continuous(_) => -1,
                    })
                    .collect();
                Ok(to_numpy(py, v, &[b])?.into_any())
            }
            Space::Box { low, .. } => {
                let v: Vec<f64> = actions
                    .into_iter()
                    .flat_map(|a| match a {
                        Action::Continuous(v) => v,
                        Action::Discrete(i) => vec![i as f64],
                    })
                    .collect();
                Ok(to_numpy(py, v, &[b, low.len()])?.into_any())
            }
        }
    }

    /// The reported policy's circuit bound to one observation `[obs_dim]` as OpenQASM 2.0
    /// with its header, as `qgail policy qasm --obs` (QC and CQC runs).
    fn to_qasm(&self, obs: &Bound<'_, PyAny>) -> PyResult<String> {
        let row = slice(&f64_array(obs, "obs", 1)?)?.to_vec();
        guard(|| {
            let q = match self.quantum.get() {
                Some(q) => q,
                None => {
                    let q = QuantumRun::open(&self.dir.path).map_err(cli_error)?;
                    self.quantum.get_or_init(|| q)
                }
            };
            q.qasm(&row, "obs").map_err(cli_error)
        })
    }

    /// The seed and episode count of the run's own final evaluation (`summary.json`).
    fn final_evaluation(&self) -> (u64, usize, bool) {
        (
            final_eval_seed(&self.cfg),
            self.cfg.final_eval_episodes,
            self.cfg.eval_deterministic,
        )
    }

    /// Evaluation on the true reward as in training: `(returns, final QFIs, the reset seed
    /// of every episode)`. Episode k resets with `stream(seed, k)`'s first draw.
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        episodes: usize,
        seed: u64,
        deterministic: bool,
    ) -> PyResult<(F64Array<'py>, F64Array<'py>, Vec<u64>)> {
        let (cfg, policy) = (&self.cfg, self.policy.as_ref());
        let ev = py.detach(|| {
            guard(|| evaluate_seeded(cfg, policy, episodes, seed, deterministic).map_err(cli_error))
        })?;
        let seeds = (0..episodes as u64)
            .map(|k| rand::Rng::random(&mut stream(seed, k)))
            .collect();
        let n = ev.len();
        let returns: Vec<f64> = ev.iter().map(|e| e.total_reward()).collect();
        let qfis: Vec<f64> = ev
            .iter()
            .map(|e| e.final_qfi().unwrap_or(f64::NAN))
            .collect();
        Ok((
            to_numpy(py, returns, &[n])?,
            to_numpy(py, qfis, &[n])?,
            seeds,
        ))
    }
}

/// `obj` as a flat vector of i64 (any integer array-like).
fn i64_vec(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<i64>> {
    let arr = obj
        .py()
        .import("numpy")?
        .call_method1("ascontiguousarray", (obj, "int64"))
        .map_err(|e| value_error(format!("{name}: expected integers ({e})")))?
        .cast_into::<numpy::PyArrayDyn<i64>>()
        .map_err(value_error)?;
    let ro = numpy::PyArrayMethods::try_readonly(&arr).map_err(value_error)?;
    Ok(ro.as_array().iter().copied().collect())
}

/// A 1-D float array as a vector.
fn f64_vec(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    Ok(slice(&f64_array(obj, name, 1)?)?.to_vec())
}

/// Write expert demonstrations in `qgail expert`'s `.npz` schema (`docs/expert-npz.md`),
/// validated the same way. `observations` is `[steps, obs_dim]`; `actions` is `[steps]`
/// integers (`discrete`) or `[steps, act_dim]` floats; `terminated` and `truncated`, when
/// given, one flag per episode.
#[pyfunction]
#[pyo3(signature = (path, env_id, observations, actions, discrete, rewards, episode_lengths,
    episode_returns, algo, seed, qfi, terminated = None, truncated = None))]
#[allow(clippy::too_many_arguments)]
pub fn save_npz(
    path: PathBuf,
    env_id: String,
    observations: &Bound<'_, PyAny>,
    actions: &Bound<'_, PyAny>,
    discrete: bool,
    rewards: &Bound<'_, PyAny>,
    episode_lengths: &Bound<'_, PyAny>,
    episode_returns: &Bound<'_, PyAny>,
    algo: String,
    seed: Option<i64>,
    qfi: Option<&Bound<'_, PyAny>>,
    terminated: Option<Vec<bool>>,
    truncated: Option<Vec<bool>>,
) -> PyResult<()> {
    let obs = f64_array(observations, "observations", 2)?;
    let obs_dim = obs.shape()[1];
    let actions = if discrete {
        DemoActions::Discrete(i64_vec(actions, "actions")?)
    } else {
        let a = f64_array(actions, "actions", 2)?;
        DemoActions::Continuous {
            dim: a.shape()[1],
            data: slice(&a)?.to_vec(),
        }
    };
    let lengths = i64_vec(episode_lengths, "episode_lengths")?
        .into_iter()
        .map(|l| usize::try_from(l).map_err(|_| value_error("`episode_lengths`: negative length")))
        .collect::<PyResult<Vec<usize>>>()?;
    let demos = Demonstrations {
        env_id,
        algo,
        seed,
        obs_dim,
        observations: slice(&obs)?.to_vec(),
        actions,
        rewards: f64_vec(rewards, "rewards")?,
        episode_lengths: lengths,
        episode_returns: f64_vec(episode_returns, "episode_returns")?,
        qfi: qfi.map(|q| f64_vec(q, "qfi")).transpose()?,
        terminated,
        truncated,
    };
    guard(|| demos.save(&path).map_err(value_error))
}
