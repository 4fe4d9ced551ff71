//! `NativeEnv`: one Rust environment (`qgail_core::tasks`) behind the Gymnasium step API.
//!
//! `qgail.gym` subclasses it together with `gymnasium.Env`, so `env.step` is this native
//! method itself (no Python frame per step). Observations are float32 for the
//! classic-control tasks (the Rust env already rounds them to f32, as Gymnasium does) and
//! float64 for the quantum sensor.

use std::sync::Mutex;

use numpy::{PyArray1, PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyAny, PyDict, PyTuple};
use qgail_core::envs::{self, Action, Env, SetState, Space};

use crate::arrays::{f64_array, slice, to_numpy};
use crate::errors::{guard, value_error};

/// A classic-control env keeps access to its internal state (for replays).
pub enum Inner {
    Classic(Box<dyn SetState>),
    Other(Box<dyn Env>),
}

impl Inner {
    pub fn make(id: &str, env_set: &[String]) -> PyResult<Self> {
        if envs::CLASSIC_IDS.contains(&id) && env_set.is_empty() {
            return Ok(Inner::Classic(
                envs::make_replayable(id).map_err(value_error)?,
            ));
        }
        Ok(Inner::Other(
            qgail_core::tasks::make_with(id, env_set).map_err(value_error)?,
        ))
    }

    pub fn env(&mut self) -> &mut dyn Env {
        match self {
            Inner::Classic(e) => e.as_mut(),
            Inner::Other(e) => e.as_mut(),
        }
    }

    pub fn env_ref(&self) -> &dyn Env {
        match self {
            Inner::Classic(e) => e.as_ref(),
            Inner::Other(e) => e.as_ref(),
        }
    }
}

/// A space as Python sees it: `("discrete", n, None)` or `("box", low, high)`.
pub fn space_tuple<'py>(py: Python<'py>, s: &Space) -> PyResult<Bound<'py, PyTuple>> {
    match s {
        Space::Discrete { n } => ("discrete", *n, py.None()).into_pyobject(py),
        Space::Box { low, high } => (
            "box",
            PyArray1::from_slice(py, low),
            PyArray1::from_slice(py, high),
        )
            .into_pyobject(py),
    }
}

/// Whether observations of `id` are float32 (classic control) or float64 (the sensor).
pub fn float32_obs(id: &str) -> bool {
    envs::CLASSIC_IDS.contains(&id)
}

/// An observation as a fresh numpy-owned array of the env's dtype (one allocation: for a
/// handful of values a copy is cheaper than handing numpy a Rust buffer to own).
pub fn obs_array<'py>(py: Python<'py>, obs: &[f64], f32_obs: bool) -> Bound<'py, PyAny> {
    if f32_obs {
        // SAFETY: the array is fresh, 1-D and C-contiguous, and every element is written
        // before it is handed to Python.
        unsafe {
            let a = PyArray1::<f32>::new(py, [obs.len()], false);
            let out = a.as_slice_mut().expect("a fresh 1-D array is contiguous");
            for (o, &x) in out.iter_mut().zip(obs) {
                *o = x as f32;
            }
            a.into_any()
        }
    } else {
        PyArray1::from_slice(py, obs).into_any()
    }
}

/// One action from Python: an integer for discrete spaces, a vector for boxes.
pub fn action_of(space: &Space, a: &Bound<'_, PyAny>) -> PyResult<Action> {
    match space {
        Space::Discrete { n } => {
            let i: i64 = a
                .extract()
                .map_err(|_| value_error(format!("action: expected an integer in 0..{n}")))?;
            usize::try_from(i)
                .map(Action::Discrete)
                .map_err(|_| value_error(format!("action: {i} is out of range 0..{n}")))
        }
        Space::Box { .. } => Ok(Action::Continuous(
            slice(&f64_array(a, "action", 1)?)?.to_vec(),
        )),
    }
}

/// Gymnasium's `(observation, reward, terminated, truncated, info)`.
type StepTuple<'py> = (Bound<'py, PyAny>, f64, bool, bool, Bound<'py, PyDict>);

#[pyclass(module = "qgail._native", name = "NativeEnv", subclass, frozen)]
pub struct NativeEnv {
    inner: Mutex<Inner>,
    id: String,
    action: Space,
    f32_obs: bool,
}

impl NativeEnv {
    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }
}

#[pymethods]
impl NativeEnv {
    /// `env_id`: a qgail task id (`CartPole-v1`, …, `sensor-dephasing`); `env_set`: the
    /// sensor's reward options `key=value` (see `qgail expert --env-set`). Extra arguments
    /// are for the Python subclass's `__init__`.
    #[new]
    #[pyo3(signature = (env_id, env_set = None, *_args, **_kwargs))]
    fn new(
        env_id: &str,
        env_set: Option<Vec<String>>,
        _args: &Bound<'_, PyTuple>,
        _kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let inner = guard(|| Inner::make(env_id, &env_set.unwrap_or_default()))?;
        let action = inner.env_ref().action_space();
        Ok(Self {
            id: inner.env_ref().id().to_string(),
            inner: Mutex::new(inner),
            action,
            f32_obs: float32_obs(env_id),
        })
    }

    /// The qgail task id.
    #[getter]
    fn qgail_id(&self) -> &str {
        &self.id
    }

    /// `(observation space, action space)` as `space_tuple`s.
    fn _spaces<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyTuple>, Bound<'py, PyTuple>)> {
        let obs = self.lock().env_ref().observation_space();
        Ok((space_tuple(py, &obs)?, space_tuple(py, &self.action)?))
    }

    /// Start an episode (`seed=None` continues the env's own stream); the observation.
    #[pyo3(signature = (seed = None))]
    fn _reset<'py>(&self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyAny>> {
        let obs = guard(|| self.lock().env().reset(seed).map_err(value_error))?;
        Ok(obs_array(py, &obs, self.f32_obs))
    }

    /// Gymnasium's step: `(observation, reward, terminated, truncated, info)`; the sensor's
    /// `info` holds `qfi`, the quantum Fisher information after the step.
    fn step<'py>(&self, py: Python<'py>, action: &Bound<'py, PyAny>) -> PyResult<StepTuple<'py>> {
        let a = action_of(&self.action, action)?;
        let s = guard(|| self.lock().env().step(&a).map_err(value_error))?;
        let info = PyDict::new(py);
        if let Some(q) = s.info.qfi {
            info.set_item("qfi", q)?;
        }
        Ok((
            obs_array(py, &s.observation, self.f32_obs),
            s.reward,
            s.terminated,
            s.truncated,
            info,
        ))
    }

    /// The internal f64 state of a classic-control task (empty before the first reset).
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        match &*self.lock() {
            Inner::Classic(e) => {
                let s = e.state();
                let n = s.len();
                to_numpy(py, s, &[n])
            }
            Inner::Other(_) => Err(value_error(format!(
                "{}: only the classic-control tasks expose their state",
                self.id
            ))),
        }
    }

    /// Start an episode from an internal state (as `qgail env replay` does); the observation.
    fn set_state<'py>(
        &self,
        py: Python<'py>,
        state: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let s = f64_array(state, "state", 1)?;
        let s = slice(&s)?;
        let obs = guard(|| match &mut *self.lock() {
            Inner::Classic(e) => e.set_state(s).map_err(value_error),
            Inner::Other(_) => Err(value_error(format!(
                "{}: only the classic-control tasks can be set to a state",
                self.id
            ))),
        })?;
        Ok(obs_array(py, &obs, self.f32_obs))
    }
}
