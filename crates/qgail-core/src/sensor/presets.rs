//! The paper's sensor presets (section 5.2): a qubit with `H = ω0/2 σ3 + Σ μ_i σ_i`
//! (eq 35) under dephasing (eq 34) or spontaneous emission (eq 37), probe `|+⟩⟨+|`.

use num_complex::Complex64;

use super::dynamics::Dynamics;
use super::lindblad::{CMat, Jump, LindbladModel};
use super::SensorError;

fn c(re: f64, im: f64) -> Complex64 {
    Complex64::new(re, im)
}

/// Pauli matrices σ1, σ2, σ3.
pub fn pauli() -> [CMat; 3] {
    let z = c(0.0, 0.0);
    [
        CMat::from_row_slice(2, 2, &[z, c(1.0, 0.0), c(1.0, 0.0), z]),
        CMat::from_row_slice(2, 2, &[z, c(0.0, -1.0), c(0.0, 1.0), z]),
        CMat::from_row_slice(2, 2, &[c(1.0, 0.0), z, z, c(-1.0, 0.0)]),
    ]
}

/// The noise channel of the sensor.
#[derive(Clone, Debug, PartialEq)]
pub enum Noise {
    /// Eq 34: `(η/2)(σn ρ σn − ρ)` with `n = (sin ϑ cos φ, sin ϑ sin φ, cos ϑ)`;
    /// controls σ1, σ2, σ3.
    Dephasing { eta: f64, theta: f64, phi: f64 },
    /// Eq 37: rates γ+ (jump σ+) and γ− (jump σ−), `σ± = (σ1 ± iσ2)/2`; controls σ1, σ2.
    Emission { gamma_plus: f64, gamma_minus: f64 },
}

impl Noise {
    /// The paper's dephasing: η = 0.1, ϑ = π/4, φ = 0.
    pub fn dephasing() -> Self {
        Noise::Dephasing {
            eta: 0.1,
            theta: std::f64::consts::FRAC_PI_4,
            phi: 0.0,
        }
    }

    /// The paper's spontaneous emission: γ+ = 0.1, γ− = 0.
    pub fn emission() -> Self {
        Noise::Emission {
            gamma_plus: 0.1,
            gamma_minus: 0.0,
        }
    }

    /// `dephasing` or `emission`.
    pub fn from_name(name: &str) -> Result<Self, SensorError> {
        match name {
            "dephasing" => Ok(Self::dephasing()),
            "emission" => Ok(Self::emission()),
            other => Err(SensorError::InvalidConfig {
                field: "noise".into(),
                reason: format!("unknown noise `{other}` (known: dephasing, emission)"),
            }),
        }
    }

    /// Short name.
    pub fn name(&self) -> &'static str {
        match self {
            Noise::Dephasing { .. } => "dephasing",
            Noise::Emission { .. } => "emission",
        }
    }

    /// Names of the control columns.
    pub fn control_names(&self) -> &'static [&'static str] {
        match self {
            Noise::Dephasing { .. } => &["mu_x", "mu_y", "mu_z"],
            Noise::Emission { .. } => &["mu_x", "mu_y"],
        }
    }
}

/// Everything that defines a sensor task. `Default` is the paper's dephasing task.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorConfig {
    pub noise: Noise,
    /// True parameter ω0 (the time unit is 1/ω0).
    pub omega0: f64,
    /// Probe state Bloch vector (|+⟩ is (1, 0, 0)).
    pub probe_bloch: [f64; 3],
    /// Control step Δt.
    pub dt: f64,
    /// Total time T (a whole number of steps).
    pub time: f64,
    /// Amplitude bound `|μ_j| ≤ bound` (None: unbounded). Environment actions are
    /// clipped to it and GRAPE is constrained to it.
    pub bound: Option<f64>,
    /// ξ of eq 33.
    pub xi: f64,
    /// The factor of every step's reward in eq 33 (the paper's "we amplify the reward with
    /// 10 times"). Default 10.
    pub reward_scale: f64,
    /// Final-step reward factor C of eq 33. Default 10: the final QFI is the task's goal,
    /// so its reward term weighs as much as roughly ten shaping steps.
    pub final_factor: f64,
}

/// Bytes per control step of the largest buffer a task allocates: the trajectory of
/// `(ρ_k, ∂ωρ_k)` kept for the adjoint gradient and by [`crate::sensor::qfi_trajectory`]
/// (two 2×2 complex matrices per step with their headers). `T/Δt` times this must fit the
/// memory budget of [`crate::limits`].
pub const STEP_BYTES: usize = 80;

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            noise: Noise::dephasing(),
            omega0: 1.0,
            probe_bloch: [1.0, 0.0, 0.0],
            dt: 0.1,
            time: 5.0,
            bound: Some(4.0),
            xi: 1.001,
            reward_scale: 10.0,
            final_factor: 10.0,
        }
    }
}

impl SensorConfig {
    /// Defaults with the given noise.
    pub fn with_noise(noise: Noise) -> Self {
        Self {
            noise,
            ..Self::default()
        }
    }

    /// Number of control steps `T/Δt`.
    pub fn steps(&self) -> Result<usize, SensorError> {
        self.validate()?;
        Ok((self.time / self.dt).round() as usize)
    }

    /// Number of control amplitudes per step.
    pub fn n_controls(&self) -> usize {
        self.noise.control_names().len()
    }

    /// Noiseless limit `T²` (eq 36 with `∂ωH = σ3/2`).
    pub fn noiseless_limit(&self) -> f64 {
        self.time * self.time
    }

    /// Check every field; errors name the field.
    pub fn validate(&self) -> Result<(), SensorError> {
        let bad = |field: &str, reason: String| {
            Err(SensorError::InvalidConfig {
                field: field.into(),
                reason,
            })
        };
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !positive(self.dt) {
            return bad("dt", format!("must be > 0, is {}", self.dt));
        }
        if !positive(self.time) {
            return bad("time", format!("must be > 0, is {}", self.time));
        }
        let steps = (self.time / self.dt).round();
        if steps < 1.0 || (steps * self.dt - self.time).abs() > 1e-9 * self.time {
            return bad(
                "time",
                format!(
                    "T = {} is not a whole number of steps Δt = {}",
                    self.time, self.dt
                ),
            );
        }
        crate::limits::check_alloc("steps = T/Δt", steps, STEP_BYTES).map_err(|e| {
            SensorError::InvalidConfig {
                field: "time".into(),
                reason: format!("T = {}, Δt = {}: {e}", self.time, self.dt),
            }
        })?;
        if !self.omega0.is_finite() {
            return bad("omega0", "must be finite".into());
        }
        if let Some(b) = self.bound {
            if !positive(b) {
                return bad("bound", format!("must be > 0 or none, is {b}"));
            }
        }
        if !self.xi.is_finite() {
            return bad("xi", "must be finite".into());
        }
        if !positive(self.reward_scale) {
            return bad(
                "reward_scale",
                format!("must be finite and > 0, is {}", self.reward_scale),
            );
        }
        if !self.final_factor.is_finite() {
            return bad("final_factor", "must be finite".into());
        }
        let r2: f64 = self.probe_bloch.iter().map(|x| x * x).sum();
        if !r2.is_finite() || r2 > 1.0 + 1e-12 {
            return bad("probe_bloch", format!("|r| must be ≤ 1, is {}", r2.sqrt()));
        }
        match self.noise {
            Noise::Dephasing { eta, theta, phi } => {
                if !(eta.is_finite() && eta >= 0.0) {
                    return bad("eta", format!("must be ≥ 0, is {eta}"));
                }
                if !theta.is_finite() || !phi.is_finite() {
                    return bad("theta/phi", "must be finite".into());
                }
            }
            Noise::Emission {
                gamma_plus,
                gamma_minus,
            } => {
                for (f, v) in [("gamma_plus", gamma_plus), ("gamma_minus", gamma_minus)] {
                    if !(v.is_finite() && v >= 0.0) {
                        return bad(f, format!("must be ≥ 0, is {v}"));
                    }
                }
            }
        }
        Ok(())
    }

    /// Probe density matrix `(I + r·σ)/2`.
    pub fn probe(&self) -> CMat {
        let [s1, s2, s3] = pauli();
        let r = self.probe_bloch;
        (CMat::identity(2, 2) + s1 * c(r[0], 0.0) + s2 * c(r[1], 0.0) + s3 * c(r[2], 0.0))
            * c(0.5, 0.0)
    }

    /// The Lindblad model of eq 34–35 or 35+37.
    pub fn model(&self) -> LindbladModel {
        let [s1, s2, s3] = pauli();
        let h0 = &s3 * c(self.omega0 / 2.0, 0.0);
        let dh0 = &s3 * c(0.5, 0.0);
        match self.noise {
            Noise::Dephasing { eta, theta, phi } => {
                let n = [
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                ];
                let sn = &s1 * c(n[0], 0.0) + &s2 * c(n[1], 0.0) + &s3 * c(n[2], 0.0);
                LindbladModel {
                    h0,
                    dh0,
                    controls: vec![s1, s2, s3],
                    jumps: vec![Jump {
                        rate: eta / 2.0,
                        op: sn,
                    }],
                }
            }
            Noise::Emission {
                gamma_plus,
                gamma_minus,
            } => {
                let sp = (&s1 + &s2 * c(0.0, 1.0)) * c(0.5, 0.0);
                let sm = (&s1 - &s2 * c(0.0, 1.0)) * c(0.5, 0.0);
                LindbladModel {
                    h0,
                    dh0,
                    controls: vec![s1, s2],
                    jumps: vec![
                        Jump {
                            rate: gamma_plus,
                            op: sp,
                        },
                        Jump {
                            rate: gamma_minus,
                            op: sm,
                        },
                    ],
                }
            }
        }
    }

    /// Exact dynamics of this task.
    pub fn dynamics(&self) -> Result<Dynamics, SensorError> {
        self.validate()?;
        Dynamics::new(&self.model(), &self.probe(), self.dt)
    }

    /// Clip one amplitude to the bound.
    pub fn clip(&self, u: f64) -> f64 {
        match self.bound {
            Some(b) => u.clamp(-b, b),
            None => u,
        }
    }
}
