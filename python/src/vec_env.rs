//! `NativeVecEnv`: `num_envs` copies of one task stepped together in one native call
//! (`qgail_core::envs::VecEnv`), with Gymnasium's "same-step" autoreset: a copy whose episode
//! ended returns its next episode's first observation, and the last one sits in
//! `infos["final_obs"]` (masked by `infos["_final_obs"]`). The GIL is released while the
//! copies step.

use std::sync::Mutex;

use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyAny, PyDict, PyTuple};
use qgail_core::envs::{Action, Space, VecEnv, VecStep};

use crate::arrays::{f64_array, slice, to_numpy};
use crate::env::{float32_obs, obs_array, space_tuple, Inner};
use crate::errors::{guard, value_error};

#[pyclass(module = "qgail._native", name = "NativeVecEnv", subclass, frozen)]
pub struct NativeVecEnv {
    venv: Mutex<VecEnv>,
    n: usize,
    obs_dim: usize,
    action: Space,
    f32_obs: bool,
}

/// Actions for every copy from a numpy array: `[N]` integers or `[N, act_dim]` floats.
fn actions_of(space: &Space, n: usize, a: &Bound<'_, PyAny>) -> PyResult<Vec<Action>> {
    match space {
        Space::Discrete { .. } => {
            let arr = match a.cast::<PyArrayDyn<i64>>() {
                Ok(arr) => arr.clone(),
                Err(_) => a
                    .py()
                    .import("numpy")?
                    .call_method1("asarray", (a, "int64"))
                    .map_err(|e| value_error(format!("actions: expected integers ({e})")))?
                    .cast_into::<PyArrayDyn<i64>>()
                    .map_err(value_error)?,
            };
            let ro = arr.try_readonly().map_err(value_error)?;
            if ro.shape() != [n] {
                return Err(value_error(format!(
                    "actions: expected shape [{n}] (one per copy), got {:?}",
                    ro.shape()
                )));
            }
            let v = ro.as_array();
            v.iter()
                .enumerate()
                .map(|(i, &x)| {
                    usize::try_from(x)
                        .map(Action::Discrete)
                        .map_err(|_| value_error(format!("actions[{i}] = {x} is negative")))
                })
                .collect()
        }
        Space::Box { low, .. } => {
            let d = low.len();
            let arr = f64_array(a, "actions", 2)?;
            if arr.shape() != [n, d] {
                return Err(value_error(format!(
                    "actions: expected shape [{n}, {d}], got {:?}",
                    arr.shape()
                )));
            }
            Ok(slice(&arr)?
                .chunks(d)
                .map(|c| Action::Continuous(c.to_vec()))
                .collect())
        }
    }
}

impl NativeVecEnv {
    fn obs<'py>(&self, py: Python<'py>, v: Vec<f64>) -> PyResult<Bound<'py, PyAny>> {
        let shape = [self.n, self.obs_dim];
        if self.f32_obs {
            let v32: Vec<f32> = v.iter().map(|&x| x as f32).collect();
            Ok(to_numpy(py, v32, &shape)?.into_any())
        } else {
            Ok(to_numpy(py, v, &shape)?.into_any())
        }
    }

    /// Gymnasium's vector `infos`: `qfi` for the sensor, `final_obs` where episodes ended.
    fn infos<'py>(&self, py: Python<'py>, s: &VecStep) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        if s.infos.iter().any(|i| i.qfi.is_some()) {
            let q: Vec<f64> = s.infos.iter().map(|i| i.qfi.unwrap_or(f64::NAN)).collect();
            let mask: Vec<bool> = s.infos.iter().map(|i| i.qfi.is_some()).collect();
            d.set_item("qfi", PyArray1::from_vec(py, q))?;
            d.set_item("_qfi", PyArray1::from_vec(py, mask))?;
        }
        if s.final_observations.iter().any(Option::is_some) {
            let objs = py
                .import("numpy")?
                .call_method1("full", (self.n, py.None(), "object"))?;
            for (i, f) in s.final_observations.iter().enumerate() {
                if let Some(o) = f {
                    objs.set_item(i, obs_array(py, o, self.f32_obs))?;
                }
            }
            let mask: Vec<bool> = s.final_observations.iter().map(Option::is_some).collect();
            d.set_item("final_obs", objs)?;
            d.set_item("_final_obs", PyArray1::from_vec(py, mask))?;
        }
        Ok(d)
    }
}

#[pymethods]
impl NativeVecEnv {
    /// `num_envs` copies of the qgail task `env_id` (`env_set`: the sensor's reward options).
    #[new]
    #[pyo3(signature = (env_id, num_envs = 1, env_set = None, *_args, **_kwargs))]
    fn new(
        env_id: &str,
        num_envs: usize,
        env_set: Option<Vec<String>>,
        _args: &Bound<'_, PyTuple>,
        _kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let opts = env_set.unwrap_or_default();
        // Bounded like a config's `num_envs` before any copy is made.
        if num_envs == 0 {
            return Err(value_error("num_envs: at least one copy"));
        }
        qgail_core::limits::check_alloc("num_envs", num_envs as f64, 1 << 16)
            .map_err(value_error)?;
        let venv = guard(|| {
            let copies = (0..num_envs)
                .map(|_| {
                    Inner::make(env_id, &opts).map(|i| match i {
                        Inner::Classic(e) => e as Box<dyn qgail_core::envs::Env>,
                        Inner::Other(e) => e,
                    })
                })
                .collect::<PyResult<Vec<_>>>()?;
            VecEnv::new(copies).map_err(value_error)
        })?;
        Ok(Self {
            n: venv.num_envs(),
            obs_dim: venv.obs_dim(),
            action: venv.action_space(),
            f32_obs: float32_obs(env_id),
            venv: Mutex::new(venv),
        })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.n
    }

    /// `(single observation space, single action space)` as space tuples.
    fn _spaces<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyTuple>, Bound<'py, PyTuple>)> {
        let obs = self
            .venv
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .observation_space();
        Ok((space_tuple(py, &obs)?, space_tuple(py, &self.action)?))
    }

    /// Reset every copy (copy i gets a seed drawn from stream i of `seed`); `[N, obs_dim]`.
    fn _reset<'py>(&self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyAny>> {
        let v = py.detach(|| {
            guard(|| {
                let mut venv = self.venv.lock().unwrap_or_else(|p| p.into_inner());
                venv.reset(seed).map_err(value_error)
            })
        })?;
        self.obs(py, v)
    }

    /// Step every copy: `(observations, rewards, terminated, truncated, infos)`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<(
        Bound<'py, PyAny>,
        Bound<'py, PyArrayDyn<f64>>,
        Bound<'py, PyArrayDyn<bool>>,
        Bound<'py, PyArrayDyn<bool>>,
        Bound<'py, PyDict>,
    )> {
        let acts = actions_of(&self.action, self.n, actions)?;
        let mut s = py.detach(|| {
            guard(|| {
                let mut venv = self.venv.lock().unwrap_or_else(|p| p.into_inner());
                venv.step(&acts).map_err(value_error)
            })
        })?;
        let infos = self.infos(py, &s)?;
        let n = self.n;
        Ok((
            self.obs(py, std::mem::take(&mut s.observations))?,
            to_numpy(py, std::mem::take(&mut s.rewards), &[n])?,
            to_numpy(py, std::mem::take(&mut s.terminated), &[n])?,
            to_numpy(py, std::mem::take(&mut s.truncated), &[n])?,
            infos,
        ))
    }
}
