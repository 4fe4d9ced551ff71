//! What GRAPE and the QFI helpers need to know about a sensor task: its Lindblad model,
//! exact dynamics, number of steps and amplitude bound. Implemented by the paper's
//! one-qubit [`SensorConfig`] and by the n-qubit [`super::multi::MultiQubitSensor`], so
//! both run through the same optimiser ([`super::grape()`]).

use super::dynamics::Dynamics;
use super::lindblad::LindbladModel;
use super::presets::SensorConfig;
use super::SensorError;

/// A controlled sensor task with piecewise-constant controls.
pub trait ControlTask: Sync {
    /// The Lindblad model (eq 25–26, 30) at the true parameter value.
    fn model(&self) -> LindbladModel;
    /// Exact dynamics of the task from its probe state.
    fn dynamics(&self) -> Result<Dynamics, SensorError>;
    /// Number of control steps `T/Δt`.
    fn steps(&self) -> Result<usize, SensorError>;
    /// Number of control amplitudes per step.
    fn n_controls(&self) -> usize;
    /// Amplitude bound `|μ_j| ≤ bound` (None: unbounded).
    fn bound(&self) -> Option<f64>;
    /// Noiseless limit of eq 36 for the task's generator.
    fn noiseless_limit(&self) -> f64;
    /// Clip one amplitude to the bound.
    fn clip(&self, u: f64) -> f64 {
        match self.bound() {
            Some(b) => u.clamp(-b, b),
            None => u,
        }
    }
}

impl ControlTask for SensorConfig {
    fn model(&self) -> LindbladModel {
        SensorConfig::model(self)
    }
    fn dynamics(&self) -> Result<Dynamics, SensorError> {
        SensorConfig::dynamics(self)
    }
    fn steps(&self) -> Result<usize, SensorError> {
        SensorConfig::steps(self)
    }
    fn n_controls(&self) -> usize {
        SensorConfig::n_controls(self)
    }
    fn bound(&self) -> Option<f64> {
        self.bound
    }
    fn noiseless_limit(&self) -> f64 {
        SensorConfig::noiseless_limit(self)
    }
}
