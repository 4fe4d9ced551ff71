//! The quantum sensor as an [`Env`]: observation eq 32, action = control amplitudes
//! (clipped to the bound), `T/Δt` steps per episode, reward eq 33.
//!
//! Reward of step `k = 0..N−1` (it takes the state from `kΔt` to `(k+1)Δt`):
//! `r_k = 10 (F(k+1) − ξ F_nc(k+1)) / F_nc(k+1)`, multiplied by the final-step factor `C`
//! on the last step (`C` = [`SensorConfig::final_factor`], default 10). `F_nc` is the QFI
//! of the uncontrolled evolution, precomputed once. `Step.info.qfi` carries `F(k+1)`.
//! The last step is `truncated` (the time horizon), never `terminated`.

use crate::envs::{Action, Env, EnvError, Space, Step, StepInfo};

use super::dynamics::Dynamics;
use super::presets::{Noise, SensorConfig};
use super::qfi::qfi;

/// Registered environment ids.
pub const ENV_IDS: &[&str] = &["sensor-dephasing", "sensor-emission"];

/// The sensor environment.
#[derive(Clone, Debug)]
pub struct SensorEnv {
    id: String,
    cfg: SensorConfig,
    dynamics: Dynamics,
    steps: usize,
    f_nc: Vec<f64>,
    /// Augmented real state `(∂x, x)`; None before the first reset.
    state: Option<Vec<f64>>,
    t: usize,
    last_qfi: f64,
}

/// The paper's environment `id` with default settings (ω0 = 1, ρ0 = |+⟩⟨+|, Δt = 0.1,
/// T = 5, bound 4, ξ = 1.001, C = 10). To change them use [`SensorEnv::new`] with a
/// modified [`SensorConfig`].
pub fn make_env(id: &str) -> Result<SensorEnv, EnvError> {
    SensorEnv::new(default_config(id)?)
}

/// The default [`SensorConfig`] of the paper's environment `id`.
pub fn default_config(id: &str) -> Result<SensorConfig, EnvError> {
    let noise = match id {
        "sensor-dephasing" => Noise::dephasing(),
        "sensor-emission" => Noise::emission(),
        other => return Err(EnvError::UnknownEnv(other.to_string(), ENV_IDS.join(", "))),
    };
    Ok(SensorConfig::with_noise(noise))
}

impl SensorEnv {
    /// Environment for any valid configuration; its id is `sensor-<noise>`.
    pub fn new(cfg: SensorConfig) -> Result<Self, EnvError> {
        let id = format!("sensor-{}", cfg.noise.name());
        let err = |e: super::SensorError| EnvError::InvalidConfig {
            env: id.clone(),
            reason: e.to_string(),
        };
        let dynamics = cfg.dynamics().map_err(err)?;
        let steps = cfg.steps().map_err(err)?;
        let f_nc = super::no_control_qfi(&cfg).map_err(err)?;
        if let Some(k) = f_nc.iter().position(|&f| f.is_nan() || f <= 0.0) {
            return Err(EnvError::InvalidConfig {
                env: id,
                reason: format!(
                    "the uncontrolled QFI after step {} is {} — reward eq 33 divides by it",
                    k + 1,
                    f_nc[k]
                ),
            });
        }
        Ok(Self {
            id,
            cfg,
            dynamics,
            steps,
            f_nc,
            state: None,
            t: 0,
            last_qfi: 0.0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SensorConfig {
        &self.cfg
    }

    /// Episode length `T/Δt`.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Uncontrolled QFI `F_nc(k)` for `k = 1..=N`.
    pub fn no_control_qfi(&self) -> &[f64] {
        &self.f_nc
    }

    /// QFI of the current state (0 at reset).
    pub fn qfi(&self) -> f64 {
        self.last_qfi
    }

    fn observe(&self) -> Vec<f64> {
        let v = self.state.as_ref().expect("reset first");
        let (rho, _) = self.dynamics.unpack(v);
        // eq 32: real parts of every element (row-major), then imaginary parts.
        let d = rho.nrows();
        let mut obs = Vec::with_capacity(2 * d * d);
        for i in 0..d {
            for j in 0..d {
                obs.push(rho[(i, j)].re);
            }
        }
        for i in 0..d {
            for j in 0..d {
                obs.push(rho[(i, j)].im);
            }
        }
        obs
    }
}

impl Env for SensorEnv {
    fn id(&self) -> &str {
        &self.id
    }

    fn observation_space(&self) -> Space {
        // Entries of a density matrix lie in [-1, 1].
        let n = 2 * self.dynamics.basis().len();
        Space::Box {
            low: vec![-1.0; n],
            high: vec![1.0; n],
        }
    }

    fn action_space(&self) -> Space {
        let p = self.dynamics.n_controls();
        let b = self.cfg.bound.unwrap_or(f64::INFINITY);
        Space::Box {
            low: vec![-b; p],
            high: vec![b; p],
        }
    }

    /// The sensor is deterministic: `seed` is accepted and has no effect.
    fn reset(&mut self, _seed: Option<u64>) -> Result<Vec<f64>, EnvError> {
        self.state = Some(self.dynamics.initial_real());
        self.t = 0;
        self.last_qfi = 0.0;
        Ok(self.observe())
    }

    fn step(&mut self, action: &Action) -> Result<Step, EnvError> {
        let Some(v) = self.state.as_ref() else {
            return Err(EnvError::NotReset {
                env: self.id.clone(),
            });
        };
        if self.t >= self.steps {
            return Err(EnvError::EpisodeFinished {
                env: self.id.clone(),
            });
        }
        let p = self.dynamics.n_controls();
        let invalid = |reason: String| EnvError::InvalidAction {
            env: self.id.clone(),
            reason,
        };
        let mu: Vec<f64> = match action {
            Action::Continuous(a) if a.len() == p => {
                if let Some(j) = a.iter().position(|u| !u.is_finite()) {
                    return Err(invalid(format!(
                        "amplitude {j} is {} (must be finite)",
                        a[j]
                    )));
                }
                a.iter().map(|&u| self.cfg.clip(u)).collect()
            }
            Action::Continuous(a) => {
                return Err(invalid(format!("expected {p} amplitudes, got {}", a.len())))
            }
            Action::Discrete(_) => {
                return Err(invalid(format!(
                    "expected {p} continuous amplitudes, got a discrete action"
                )))
            }
        };
        let next = self.dynamics.step_real(v, &mu);
        let (rho, drho) = self.dynamics.unpack(&next);
        let f = qfi(&rho, &drho);
        self.state = Some(next);
        self.t += 1;
        self.last_qfi = f;
        let f_nc = self.f_nc[self.t - 1];
        let mut reward = 10.0 * (f - self.cfg.xi * f_nc) / f_nc;
        let last = self.t == self.steps;
        if last {
            reward *= self.cfg.final_factor;
        }
        Ok(Step {
            observation: self.observe(),
            reward,
            terminated: false,
            truncated: last,
            info: StepInfo { qfi: Some(f) },
        })
    }

    /// The sensor has no RNG: its snapshot is the augmented state `(∂x, x)`, the step
    /// counter and the last QFI.
    fn snapshot(&self) -> Result<crate::envs::EnvSnapshot, EnvError> {
        Ok(crate::envs::EnvSnapshot {
            id: self.id.clone(),
            state: self.state.clone().unwrap_or_default(),
            elapsed: self.t,
            started: self.state.is_some(),
            finished: self.t >= self.steps,
            rng: None,
            extra: vec![self.last_qfi],
        })
    }

    fn restore(&mut self, s: &crate::envs::EnvSnapshot) -> Result<(), EnvError> {
        let len = self.dynamics.initial_real().len();
        s.check(&self.id, &[0, len])?;
        if s.elapsed > self.steps || s.extra.len() != 1 || s.started == s.state.is_empty() {
            return Err(EnvError::InvalidState {
                env: self.id.clone(),
                reason: format!(
                    "snapshot at step {} of {} is inconsistent",
                    s.elapsed, self.steps
                ),
            });
        }
        self.state = s.started.then(|| s.state.clone());
        self.t = s.elapsed;
        self.last_qfi = s.extra[0];
        Ok(())
    }
}
