//! The quantum sensor as an [`Env`]: observation eq 32, action = control amplitudes
//! (clipped to the bound), `T/Δt` steps per episode, reward eq 33. The same environment
//! runs the paper's qubit and the n-qubit sensor of [`super::multi`] (n ≤ 4).
//!
//! n qubits: the observation is eq 32 on the `2ⁿ × 2ⁿ` density matrix (real parts of every
//! entry row-major, then imaginary parts: `2·4ⁿ` numbers, 32 for two qubits), and the action
//! every control amplitude, in [`MultiQubitSensor::control_names`]' order (per-qubit fields,
//! then the σz⊗σz couplings). The QC policy encodes one observation entry per qubit, so
//! beyond one qubit the policy is the CQC one (`kind = "cqc"`), whose classical front layer
//! maps the `2·4ⁿ` entries to the circuit's inputs (`configs/sensor_dephasing_n2_qgail.toml`).
//! F and `F_nc` are the n-qubit QFIs, so eq 33 is unchanged.
//!
//! Reward of step `k = 0..N−1` (it takes the state from `kΔt` to `(k+1)Δt`):
//! `r_k = 10 (F(k+1) − ξ F_nc(k+1)) / F_nc(k+1)`, multiplied by the final-step factor `C`
//! on the last step (`C` = [`SensorConfig::final_factor`], default 10; the leading 10 is
//! [`SensorConfig::reward_scale`]). `F_nc` is the QFI
//! of the uncontrolled evolution, precomputed once. `Step.info.qfi` carries `F(k+1)`.
//! The last step is `truncated` (the time horizon), never `terminated`.
//!
//! Several parameters (`-mp` ids, [`super::mp`]): F in eq 33 becomes the effective information
//! `F_W = 1/Tr(W F⁻¹)` with `W = I` (F the QFI matrix of ω and η), and `F_nc` the same of the
//! uncontrolled evolution: `r_k = 10 (F_W(k+1) − ξ F_W,nc(k+1)) / F_W,nc(k+1)`, times `C` on the
//! last step. `F_W` grows as the bound `Tr(W F⁻¹)` falls, so maximising the return lowers the
//! bound at T (the terminal term dominates with `C = 10`, as for one parameter), and with one
//! parameter `F_W = F`: this *is* eq 33. A state whose QFI matrix is singular (the bound is
//! infinite) has `F_W = 0`. `Step.info.qfi` (and so every "QFI" of a training run on an `-mp`
//! task) carries `F_W(k+1)`; the bound is its inverse. The state is ω's `(∂ωx, x)` followed by
//! η's `(∂ηx, x)`; the observation is eq 32 on ρ as before.

use crate::envs::{Action, Env, EnvError, Space, Step, StepInfo};

use super::dynamics::Dynamics;
use super::ids::{default_config, task_id};
use super::mp::{MpSensor, Params};
use super::multi::{MultiQubitConfig, MultiQubitSensor};
use super::presets::SensorConfig;
use super::qfi::qfi;
use super::task::ControlTask;

/// The sensor environment, on the paper's qubit or on n ≤ 4 qubits.
#[derive(Clone, Debug)]
pub struct SensorEnv {
    id: String,
    sensor: MultiQubitSensor,
    dynamics: Dynamics,
    /// The ω and η derivatives (`-mp` ids); None for ω alone.
    mp: Option<Box<MpSensor>>,
    steps: usize,
    f_nc: Vec<f64>,
    /// Augmented real state `(∂x, x)`; None before the first reset.
    state: Option<Vec<f64>>,
    t: usize,
    last_qfi: f64,
}

/// The environment of the sensor task `id` with default settings ([`default_config`]):
/// `sensor-dephasing`, `sensor-emission-T10-dt0.05` (appendix D's T = 10 runs),
/// `sensor-dephasing-n2` (two qubits). To change anything else use [`SensorEnv::new`] or
/// [`SensorEnv::with_qubits`] with a modified config.
pub fn make_env(id: &str) -> Result<SensorEnv, EnvError> {
    SensorEnv::with_qubits(default_config(id)?)
}

/// The observation space of `cfg`'s environment (eq 32): the real and imaginary parts of
/// the `2ⁿ × 2ⁿ` density matrix's entries, `2·4ⁿ` numbers in [−1, 1] (8 for the paper's
/// qubit, 32 for two qubits).
pub fn observation_space(cfg: &MultiQubitConfig) -> Space {
    let d = 1usize << cfg.qubits;
    let n = 2 * d * d;
    Space::Box {
        low: vec![-1.0; n],
        high: vec![1.0; n],
    }
}

/// The action space of `cfg`'s environment: every control amplitude within the bound (the
/// one-qubit controls on each qubit, then the n − 1 σz⊗σz couplings; [`MultiQubitSensor`]).
pub fn action_space(cfg: &MultiQubitConfig) -> Space {
    let p = cfg.qubits * cfg.base.n_controls() + cfg.qubits.saturating_sub(1);
    let b = cfg.base.bound.unwrap_or(f64::INFINITY);
    Space::Box {
        low: vec![-b; p],
        high: vec![b; p],
    }
}

impl SensorEnv {
    /// Environment of the paper's one-qubit sensor for any valid configuration.
    pub fn new(cfg: SensorConfig) -> Result<Self, EnvError> {
        Self::with_qubits(MultiQubitConfig {
            base: cfg,
            ..MultiQubitConfig::default()
        })
    }

    /// Environment of the n-qubit sensor `cfg` (one qubit is [`Self::new`]'s, exactly).
    pub fn with_qubits(cfg: MultiQubitConfig) -> Result<Self, EnvError> {
        let id = task_id(&cfg);
        let err = |e: super::SensorError| EnvError::InvalidConfig {
            env: id.clone(),
            reason: e.to_string(),
        };
        let sensor = MultiQubitSensor::new(cfg).map_err(err)?;
        let dynamics = sensor.dynamics().map_err(err)?;
        let steps = sensor.steps().map_err(err)?;
        let mp = match sensor.config().params {
            Params::Omega => None,
            Params::OmegaEta => Some(Box::new(
                MpSensor::with_default_weights(sensor.clone()).map_err(err)?,
            )),
        };
        let f_nc = match &mp {
            None => super::no_control_qfi(&sensor).map_err(err)?,
            Some(mp) => {
                let zeros = vec![0.0; sensor.n_controls()];
                let mut v = mp.initial_real();
                (0..steps)
                    .map(|_| {
                        v = mp.step_real(&v, &zeros);
                        effective_information(mp, &v)
                    })
                    .collect()
            }
        };
        if let Some(k) = f_nc.iter().position(|&f| f.is_nan() || f <= 0.0) {
            return Err(EnvError::InvalidConfig {
                env: id,
                reason: format!(
                    "the uncontrolled {} after step {} is {} — reward eq 33 divides by it",
                    if mp.is_some() {
                        "1/Tr(W F⁻¹)"
                    } else {
                        "QFI"
                    },
                    k + 1,
                    f_nc[k]
                ),
            });
        }
        Ok(Self {
            id,
            sensor,
            dynamics,
            mp,
            steps,
            f_nc,
            state: None,
            t: 0,
            last_qfi: 0.0,
        })
    }

    /// The one-qubit configuration (every qubit's for n qubits: noise, Δt, T, bound, ξ, C).
    pub fn config(&self) -> &SensorConfig {
        &self.sensor.config().base
    }

    /// The sensor task (its model, probe and controls; GRAPE runs on it).
    pub fn sensor(&self) -> &MultiQubitSensor {
        &self.sensor
    }

    /// Episode length `T/Δt`.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The multi-parameter task (`-mp` ids), whose GRAPE minimises `Tr(W F⁻¹)`.
    pub fn mp(&self) -> Option<&MpSensor> {
        self.mp.as_deref()
    }

    /// Uncontrolled QFI `F_nc(k)` for `k = 1..=N` (`1/Tr(W F⁻¹)` for `-mp` ids).
    pub fn no_control_qfi(&self) -> &[f64] {
        &self.f_nc
    }

    /// QFI of the current state (0 at reset; `1/Tr(W F⁻¹)` for `-mp` ids).
    pub fn qfi(&self) -> f64 {
        self.last_qfi
    }

    fn observe(&self) -> Vec<f64> {
        let v = self.state.as_ref().expect("reset first");
        let one = 2 * self.dynamics.basis().len();
        let (rho, _) = self.dynamics.unpack(&v[..one]);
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

/// `1/Tr(W F⁻¹)` of a combined state, 0 where F is singular (the bound is infinite).
fn effective_information(mp: &MpSensor, v: &[f64]) -> f64 {
    mp.bound_of(v).map_or(0.0, |j| 1.0 / j)
}

impl Env for SensorEnv {
    fn id(&self) -> &str {
        &self.id
    }

    fn observation_space(&self) -> Space {
        observation_space(self.sensor.config())
    }

    fn action_space(&self) -> Space {
        action_space(self.sensor.config())
    }

    /// The sensor is deterministic: `seed` is accepted and has no effect.
    fn reset(&mut self, _seed: Option<u64>) -> Result<Vec<f64>, EnvError> {
        self.state = Some(match &self.mp {
            None => self.dynamics.initial_real(),
            Some(mp) => mp.initial_real(),
        });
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
                a.iter().map(|&u| self.sensor.clip(u)).collect()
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
        let (next, f) = match &self.mp {
            None => {
                let next = self.dynamics.step_real(v, &mu);
                let (rho, drho) = self.dynamics.unpack(&next);
                let f = qfi(&rho, &drho);
                (next, f)
            }
            Some(mp) => {
                let next = mp.step_real(v, &mu);
                let f = effective_information(mp, &next);
                (next, f)
            }
        };
        self.state = Some(next);
        self.t += 1;
        self.last_qfi = f;
        let f_nc = self.f_nc[self.t - 1];
        let mut reward = self.config().reward_scale * (f - self.config().xi * f_nc) / f_nc;
        let last = self.t == self.steps;
        if last {
            reward *= self.config().final_factor;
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
            opaque: String::new(),
        })
    }

    fn restore(&mut self, s: &crate::envs::EnvSnapshot) -> Result<(), EnvError> {
        let len = match &self.mp {
            None => self.dynamics.initial_real().len(),
            Some(mp) => mp.initial_real().len(),
        };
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
