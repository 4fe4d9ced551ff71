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
/// T = 5, bound 4, ξ = 1.001, C = 10), or with another evolution time and step when the id
/// says so: `sensor-dephasing-T10`, `sensor-emission-T10-dt0.05` ([`task_id`]; appendix D's
/// T = 10 runs). To change anything else use [`SensorEnv::new`] with a modified
/// [`SensorConfig`].
pub fn make_env(id: &str) -> Result<SensorEnv, EnvError> {
    SensorEnv::new(default_config(id)?)
}

/// The default [`SensorConfig`] of the paper's environment `id`.
pub fn default_config(id: &str) -> Result<SensorConfig, EnvError> {
    let unknown = || {
        EnvError::UnknownEnv(
            id.to_string(),
            format!(
                "{} (optionally with -T<time> and -dt<step>)",
                ENV_IDS.join(", ")
            ),
        )
    };
    let (base, suffix) = ENV_IDS
        .iter()
        .find_map(|b| id.strip_prefix(b).map(|rest| (*b, rest)))
        .ok_or_else(unknown)?;
    let mut cfg = SensorConfig::with_noise(match base {
        "sensor-dephasing" => Noise::dephasing(),
        _ => Noise::emission(),
    });
    if suffix.is_empty() {
        return Ok(cfg);
    }
    let bad = |reason: String| EnvError::InvalidConfig {
        env: id.to_string(),
        reason,
    };
    let Some(suffix) = suffix.strip_prefix('-') else {
        return Err(unknown());
    };
    for part in suffix.split('-') {
        let (slot, digits) = if let Some(d) = part.strip_prefix("dt") {
            (&mut cfg.dt, d)
        } else if let Some(d) = part.strip_prefix('T') {
            (&mut cfg.time, d)
        } else {
            return Err(bad(format!(
                "`{part}`: a sensor id takes `-T<time>` and `-dt<step>`, e.g. {base}-T10"
            )));
        };
        *slot = digits
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v > 0.0)
            .ok_or_else(|| bad(format!("`{part}`: expected a positive number")))?;
    }
    cfg.validate().map_err(|e| bad(e.to_string()))?;
    let canonical = task_id(&cfg);
    if canonical != id {
        return Err(bad(format!("write this task as `{canonical}`")));
    }
    Ok(cfg)
}

/// The task id of `cfg`: `sensor-<noise>`, then `-T<time>` and `-dt<Δt>` where they differ
/// from the paper's T = 5 and Δt = 0.1 (other settings are not part of the id).
pub fn task_id(cfg: &SensorConfig) -> String {
    let d = SensorConfig::default();
    let mut id = format!("sensor-{}", cfg.noise.name());
    if cfg.time != d.time {
        id.push_str(&format!("-T{}", cfg.time));
    }
    if cfg.dt != d.dt {
        id.push_str(&format!("-dt{}", cfg.dt));
    }
    id
}

/// The observation space of `cfg`'s environment (eq 32): the real and imaginary parts of
/// the density matrix's `d²` coordinates in the Hermitian basis, each in [−1, 1].
pub fn observation_space(cfg: &SensorConfig) -> Space {
    let d = cfg.probe().nrows();
    let n = 2 * d * d;
    Space::Box {
        low: vec![-1.0; n],
        high: vec![1.0; n],
    }
}

/// The action space of `cfg`'s environment: one amplitude per control within the bound.
pub fn action_space(cfg: &SensorConfig) -> Space {
    let p = cfg.n_controls();
    let b = cfg.bound.unwrap_or(f64::INFINITY);
    Space::Box {
        low: vec![-b; p],
        high: vec![b; p],
    }
}

/// Whether `id` names a sensor task ([`default_config`] accepts it).
pub fn is_sensor_id(id: &str) -> bool {
    default_config(id).is_ok()
}

impl SensorEnv {
    /// Environment for any valid configuration; its id is `sensor-<noise>`.
    pub fn new(cfg: SensorConfig) -> Result<Self, EnvError> {
        let id = task_id(&cfg);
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
        observation_space(&self.cfg)
    }

    fn action_space(&self) -> Space {
        action_space(&self.cfg)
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
            opaque: String::new(),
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
