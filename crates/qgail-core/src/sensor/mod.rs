//! Noisy quantum sensor: Lindblad evolution, exact QFI, GRAPE (eq 25–37).
//!
//! - [`lindblad`]: real (Hermitian-basis) superoperators of a controlled Lindblad model.
//! - [`expm`]: matrix exponential and its Fréchet derivative (generic over size).
//! - [`block`]: the same for block upper-triangular generators, blockwise (fast path).
//! - [`taylor`]: the step exponentials applied to vectors over sparse superoperators (n ≥ 2).
//! - [`dynamics`]: exact propagation of `(∂ωρ, ρ)` and the adjoint QFI gradient.
//! - [`qfi`]: SLD, QFI and quantum Cramér–Rao bound (eq 27–29).
//! - [`presets`]: the paper's dephasing and spontaneous-emission qubit ([`SensorConfig`]).
//! - [`all_paulis`]: the same qubit with the controls σ1 σ2 σ3 under either noise ([`AllPaulis`]).
//! - [`multi`]: the same sensor on n = 1..4 qubits with σz⊗σz couplings ([`MultiQubitSensor`]).
//! - [`mp`]: ω and the noise rate η estimated jointly: QFI matrix, `Tr(W F⁻¹)`, its GRAPE and
//!   the classical Fisher information of fixed measurements (`-mp` task ids).
//! - [`task`]: what GRAPE needs of a task ([`ControlTask`]), for both.
//! - [`grape`] + [`lbfgs`]: the GRAPE benchmark (bounded L-BFGS with seeded restarts).
//! - [`env`]: the sensor as an [`crate::envs::Env`] (observation eq 32, reward eq 33), on
//!   one qubit or n; [`ids`]: its task ids (`sensor-dephasing`, `sensor-dephasing-n2`).
//! - [`controls`]: control-sequence CSV files.
//!
//! Derivations of the QFI gradient and of GRAPE are in `src/sensor/notes.md`.

pub mod all_paulis;
pub mod block;
pub mod controls;
pub mod dynamics;
pub mod env;
pub mod expm;
pub mod grape;
pub mod ids;
pub mod lbfgs;
pub mod lindblad;
pub mod mp;
pub mod multi;
pub mod presets;
pub mod qfi;
#[cfg(test)]
mod reference;
pub mod task;
pub mod taylor;

use thiserror::Error;

pub use all_paulis::AllPaulis;
pub use dynamics::Dynamics;
pub use env::{make_env, SensorEnv};
pub use grape::{grape, GrapeOptions, GrapeResult};
pub use ids::{default_config, is_sensor_id, task_id, ENV_IDS};
pub use multi::{MultiQubitConfig, MultiQubitSensor, Probe};
pub use presets::{Noise, SensorConfig};
pub use task::ControlTask;

/// Errors of the sensor module; each names what to fix.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SensorError {
    #[error("invalid sensor config: `{field}` {reason}")]
    InvalidConfig { field: String, reason: String },
    #[error("invalid Lindblad model: `{field}` {reason}")]
    InvalidModel { field: String, reason: String },
    #[error("invalid controls: {0}")]
    InvalidControls(String),
    #[error(
        "the {matrix} is singular (eigenvalues {min:.3e} to {max:.3e}): some combination of the \
         parameters cannot be estimated from this state, so Tr(W F⁻¹) is infinite; use a longer \
         time, other controls or fewer parameters (`--params omega`)"
    )]
    Singular { matrix: String, min: f64, max: f64 },
}

/// Flatten per-step rows into the row-major layout used by [`Dynamics`].
pub fn flatten(controls: &[Vec<f64>], n_controls: usize) -> Result<Vec<f64>, SensorError> {
    let mut flat = Vec::with_capacity(controls.len() * n_controls);
    for (k, row) in controls.iter().enumerate() {
        if row.len() != n_controls {
            return Err(SensorError::InvalidControls(format!(
                "step {k} has {} amplitudes, expected {n_controls}",
                row.len()
            )));
        }
        flat.extend_from_slice(row);
    }
    Ok(flat)
}

/// Final QFI `F(T)` of a control sequence (one row of amplitudes per step, used as
/// given: no clipping). Errors if the row count is not `T/Δt` or a value is not finite.
pub fn final_qfi<T: ControlTask + ?Sized>(
    cfg: &T,
    controls: &[Vec<f64>],
) -> Result<f64, SensorError> {
    let dynamics = cfg.dynamics()?;
    let flat = flatten(controls, cfg.n_controls())?;
    Ok(dynamics.final_state(&flat, cfg.steps()?)?.sld.qfi)
}

/// QFI after each step `k = 1..=N` of a control sequence (used as given).
pub fn qfi_trajectory<T: ControlTask + ?Sized>(
    cfg: &T,
    controls: &[Vec<f64>],
) -> Result<Vec<f64>, SensorError> {
    let dynamics = cfg.dynamics()?;
    let steps = cfg.steps()?;
    if controls.len() != steps {
        return Err(SensorError::InvalidControls(format!(
            "expected {steps} steps (T/Δt), found {}",
            controls.len()
        )));
    }
    let flat = flatten(controls, cfg.n_controls())?;
    Ok(dynamics
        .trajectory(&flat)?
        .iter()
        .skip(1)
        .map(|(rho, drho)| qfi::qfi(rho, drho))
        .collect())
}

/// QFI after each step without control, `F_nc(k)` for `k = 1..=N`.
pub fn no_control_qfi<T: ControlTask + ?Sized>(cfg: &T) -> Result<Vec<f64>, SensorError> {
    let zeros = vec![vec![0.0; cfg.n_controls()]; cfg.steps()?];
    qfi_trajectory(cfg, &zeros)
}
