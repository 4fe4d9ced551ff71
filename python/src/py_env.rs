//! A Python environment behind qgail's [`Env`] trait, so that Algorithm 1 trains on any
//! Gymnasium environment through the same library code as on the built-in tasks.
//!
//! The Python side (`qgail/envs.py`) wraps the user's environment in an adapter that speaks
//! qgail's flat form: `reset(seed) -> obs`, `step(action) -> (obs, reward, terminated,
//! truncated)` with `obs` a flat float64 array (one-hot for a discrete space) and the action
//! an index or a list of floats; `snapshot() -> bytes` and `restore(bytes)` (a pickle of the
//! environment) for checkpoints. [`register_env`] puts a factory of such adapters into
//! qgail's task table ([`qgail_core::tasks::custom`]); each copy the run makes calls the
//! factory once. Every call takes the GIL (the run itself runs with the GIL released), and
//! what comes back is checked: its length, finiteness, a reward that is a finite number.

use numpy::{PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyAny, PyBytes, PyTuple};
use qgail_core::envs::{Action, Env, EnvError, EnvSnapshot, Space, Step, StepInfo};
use qgail_core::tasks::custom::{self, CustomTask};

use crate::errors::value_error;

thread_local! {
    /// Whether this thread's Python thread state is kept (see [`keep_thread_state`]).
    static KEPT: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Give this (Rust) thread a Python thread state that outlives each call. Without it, every
/// `Python::attach` on a thread Python did not start creates a thread state and destroys it
/// again on release, about 30 µs of the 40 µs per environment step the adapter cost (measured with
/// `scripts/own-env.py overhead`); with it, an attach only takes the GIL. The state is
/// registered once per thread (the GIL taken and at once released, the state kept) and
/// cleared with the interpreter.
fn keep_thread_state() {
    KEPT.with(|kept| {
        if !kept.get() {
            // SAFETY: called with the GIL not held by this thread: a `PyEnv` is stepped only
            // by the library's rollouts, which run on Rust threads or inside `py.detach`, never
            // from Python code; `PyGILState_Ensure` creates and activates this thread's state and takes
            // the GIL, and `PyEval_SaveThread` releases the GIL while the state stays
            // registered, so later `PyGILState_Ensure` calls find it and only re-acquire.
            unsafe {
                pyo3::ffi::PyGILState_Ensure();
                pyo3::ffi::PyEval_SaveThread();
            }
            kept.set(true);
        }
    });
}

/// One copy of a Python environment (see the module docs).
struct PyEnv {
    id: String,
    observation_space: Space,
    action_space: Space,
    adapter: Py<PyAny>,
    started: bool,
    finished: bool,
    elapsed: usize,
}

impl PyEnv {
    fn fail(&self, what: &str, e: PyErr) -> EnvError {
        EnvError::Other(format!(
            "{}: the Python environment's {what} raised {e}",
            self.id
        ))
    }

    fn bad(&self, reason: String) -> EnvError {
        EnvError::InvalidState {
            env: self.id.clone(),
            reason,
        }
    }

    /// A flat observation from Python, checked against the registered space.
    fn observation(&self, obs: &Bound<'_, PyAny>) -> Result<Vec<f64>, EnvError> {
        let arr: PyReadonlyArray1<f64> = obs
            .extract()
            .map_err(|e| self.bad(format!("the observation is not a flat float64 array: {e}")))?;
        let v = arr.to_vec().map_err(|e| self.bad(e.to_string()))?;
        let n = self.observation_space.dim();
        if v.len() != n {
            return Err(self.bad(format!(
                "the observation has {} components, the observation space {n}",
                v.len()
            )));
        }
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(self.bad(format!(
                "observation component {i} is {} (must be finite)",
                v[i]
            )));
        }
        Ok(v)
    }
}

impl Env for PyEnv {
    fn id(&self) -> &str {
        &self.id
    }

    fn observation_space(&self) -> Space {
        self.observation_space.clone()
    }

    fn action_space(&self) -> Space {
        self.action_space.clone()
    }

    fn reset(&mut self, seed: Option<u64>) -> Result<Vec<f64>, EnvError> {
        keep_thread_state();
        let obs = Python::attach(|py| {
            let out = self
                .adapter
                .bind(py)
                .call_method1("reset", (seed,))
                .map_err(|e| self.fail("reset", e))?;
            self.observation(&out)
        })?;
        self.started = true;
        self.finished = false;
        self.elapsed = 0;
        Ok(obs)
    }

    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        if !self.started {
            return Err(EnvError::NotReset {
                env: self.id.clone(),
            });
        }
        if self.finished {
            return Err(EnvError::EpisodeFinished {
                env: self.id.clone(),
            });
        }
        qgail_core::envs::check_action(&self.id, &self.action_space, action)?;
        keep_thread_state();
        let (observation, reward, terminated, truncated) = Python::attach(|py| {
            let adapter = self.adapter.bind(py);
            let out = match action {
                Action::Discrete(a) => adapter.call_method1("step", (*a,)),
                Action::Continuous(v) => adapter.call_method1("step", (v.clone(),)),
            }
            .map_err(|e| self.fail("step", e))?;
            let t = out
                .cast::<PyTuple>()
                .map_err(|_| self.bad("step did not return a tuple".into()))?;
            if t.len() != 4 {
                return Err(self.bad(format!("step returned {} values, not 4", t.len())));
            }
            let item = |i: usize| t.get_item(i).map_err(|e| self.fail("step", e));
            let obs = self.observation(&item(0)?)?;
            let reward: f64 = item(1)?
                .extract()
                .map_err(|e| self.bad(format!("the reward is not a number: {e}")))?;
            if !reward.is_finite() {
                return Err(self.bad(format!("the reward is {reward} (must be finite)")));
            }
            let flag = |i: usize, name: &str| -> Result<bool, EnvError> {
                item(i)?
                    .extract()
                    .map_err(|e| self.bad(format!("`{name}` is not a bool: {e}")))
            };
            Ok((obs, reward, flag(2, "terminated")?, flag(3, "truncated")?))
        })?;
        self.elapsed += 1;
        self.finished = terminated || truncated;
        Ok(Step {
            observation,
            reward,
            terminated,
            truncated,
            info: StepInfo::default(),
        })
    }

    fn snapshot(&self) -> Result<EnvSnapshot, EnvError> {
        let bytes: Vec<u8> = Python::attach(|py| {
            let b = self
                .adapter
                .bind(py)
                .call_method0("snapshot")
                .map_err(|e| {
                    self.fail(
                        "snapshot (a pickle of the environment, for the checkpoint)",
                        e,
                    )
                })?;
            let b = b
                .cast::<PyBytes>()
                .map_err(|_| self.bad("snapshot did not return bytes".into()))?;
            Ok::<_, EnvError>(b.as_bytes().to_vec())
        })?;
        Ok(EnvSnapshot {
            id: self.id.clone(),
            state: Vec::new(),
            elapsed: self.elapsed,
            started: self.started,
            finished: self.finished,
            rng: None,
            extra: Vec::new(),
            opaque: hex(&bytes),
        })
    }

    fn restore(&mut self, s: &EnvSnapshot) -> Result<(), EnvError> {
        s.check(&self.id, &[0])?;
        let bytes =
            unhex(&s.opaque).ok_or_else(|| self.bad("the snapshot's pickle is not hex".into()))?;
        Python::attach(|py| {
            self.adapter
                .bind(py)
                .call_method1("restore", (PyBytes::new(py, &bytes),))
                .map(|_| ())
                .map_err(|e| self.fail("restore", e))
        })?;
        self.started = s.started;
        self.finished = s.finished;
        self.elapsed = s.elapsed;
        Ok(())
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn unhex(s: &str) -> Option<Vec<u8>> {
    if !s.len().is_multiple_of(2) {
        return None;
    }
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(s.get(i..i + 2)?, 16).ok())
        .collect()
}

/// A space from its Python description: `("discrete", n)` or `("box", low, high)`.
fn space(what: &str, desc: &Bound<'_, PyAny>) -> PyResult<Space> {
    let kind: String = desc.get_item(0)?.extract()?;
    match kind.as_str() {
        "discrete" => Ok(Space::Discrete {
            n: desc.get_item(1)?.extract()?,
        }),
        "box" => Ok(Space::Box {
            low: desc.get_item(1)?.extract()?,
            high: desc.get_item(2)?.extract()?,
        }),
        other => Err(value_error(format!(
            "{what} space: unknown kind {other:?} (discrete or box)"
        ))),
    }
}

/// Register a Python environment as qgail task `id`: `factory()` returns a new adapter (see
/// the module docs); the spaces are `("discrete", n)` or `("box", low, high)`.
#[pyfunction]
#[pyo3(signature = (id, factory, observation_space, action_space, time_limit = None))]
pub fn register_env(
    id: String,
    factory: Py<PyAny>,
    observation_space: &Bound<'_, PyAny>,
    action_space: &Bound<'_, PyAny>,
    time_limit: Option<usize>,
) -> PyResult<()> {
    let obs = space("observation", observation_space)?;
    let act = space("action", action_space)?;
    let (id2, obs2, act2) = (id.clone(), obs.clone(), act.clone());
    let maker = move || -> Result<Box<dyn Env>, EnvError> {
        let adapter = Python::attach(|py| factory.call0(py)).map_err(|e| {
            EnvError::Other(format!("{id2}: making the Python environment raised {e}"))
        })?;
        Ok(Box::new(PyEnv {
            id: id2.clone(),
            observation_space: obs2.clone(),
            action_space: act2.clone(),
            adapter,
            started: false,
            finished: false,
            elapsed: 0,
        }))
    };
    let task = CustomTask::new(&id, obs, act, time_limit, Box::new(maker)).map_err(value_error)?;
    custom::register(task);
    Ok(())
}

/// Remove task `id` from qgail's table; returns whether it was there.
#[pyfunction]
pub fn unregister_env(id: &str) -> bool {
    custom::unregister(id)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_round_trips_and_rejects_garbage() {
        let b = [0u8, 1, 127, 128, 255];
        assert_eq!(unhex(&hex(&b)).unwrap(), b);
        assert_eq!(unhex("abc"), None);
        assert_eq!(unhex("zz"), None);
    }
}
