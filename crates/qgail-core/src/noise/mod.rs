//! Noisy evaluation of a [`Circuit`]: the expectations **h** = (⟨O_1⟩, …, ⟨O_K⟩) of every
//! input row under a [`NoiseModel`], in the same `[batch, K]` layout as
//! [`crate::quantum::batch::forward`].
//!
//! - [`NoiseModel`]: depolarizing and amplitude-damping channels after every gate (rates
//!   for one- and two-qubit gates) and readout bit flips; parsed from
//!   `depolarizing:P[/P2][,amplitude-damping:G[/G2]][,readout:R]` (`docs/noise.md`).
//! - [`Simulation`]: the exact density matrix ([`Method::DensityMatrix`], up to
//!   [`MAX_DENSITY_QUBITS`] qubits) or Monte-Carlo trajectories
//!   ([`Method::Trajectories`]), optionally with finite shots on top; seeded.
//! - [`estimate`] returns the values and their standard errors, [`expectations`] just the
//!   values. Rows run in parallel on rayon; every random draw comes from a
//!   [`crate::rng::stream`] indexed by row and chunk, never by thread.
//!
//! The channel maths (Kraus operators, readout on Pauli strings, the trajectory
//! unravelling and its error) is in `notes.md`. Noise knows nothing of policies or RL.

pub mod adjoint;
pub mod channels;
pub mod density;
pub mod ledger;
mod model;
pub mod op;
pub mod sample;
pub mod shift;
mod simulation;
mod stats;
pub mod trajectory;

pub use density::MAX_DENSITY_QUBITS;
pub use model::{NoiseModel, Rates};
pub use simulation::{Method, Simulation, MAX_TRAJECTORIES};

use crate::quantum::{Circuit, Gate, QuantumError};

/// Errors from building a noise model or simulating with it; messages name the field.
#[derive(Debug, thiserror::Error)]
pub enum NoiseError {
    #[error("noise model `{text}`: {why}")]
    Parse { text: String, why: String },
    #[error("{field} = {value} is outside [0, 1]")]
    Rate { field: String, value: f64 },
    #[error("simulation `{text}`: {why}")]
    Simulation { text: String, why: String },
    #[error("{0}")]
    Invalid(String),
    #[error("density-matrix simulation of {n} qubits needs {need} per matrix; it is limited to {max} qubits (use trajectories)", max = MAX_DENSITY_QUBITS)]
    TooLarge { n: usize, need: String },
    #[error("could not allocate {need} for the density matrices of {n} qubits (use trajectories)")]
    OutOfMemory { n: usize, need: String },
    #[error(transparent)]
    Circuit(#[from] QuantumError),
}

/// Noisy estimates of **h** for a batch, both `[batch, K]` row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// ⟨O_k⟩ of each row (exact for the density matrix without shots).
    pub values: Vec<f64>,
    /// The standard error of each value: 0 where exact, +∞ where fewer than two
    /// independent samples were drawn.
    pub std_err: Vec<f64>,
}

/// Noisy **h** with standard errors. `inputs` is `[batch, n_inputs]` row-major, as for
/// [`crate::quantum::batch::forward`].
pub fn estimate(
    circuit: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
    model: &NoiseModel,
    sim: &Simulation,
) -> Result<Estimate, NoiseError> {
    estimate_shifted(circuit, params, inputs, batch, model, sim, None)
}

/// [`estimate`] with the angle of gate `shift.0` offset by `shift.1` in every row (the
/// parameter-shift rule's ±π/2, [`shift`]).
pub fn estimate_shifted(
    circuit: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
    model: &NoiseModel,
    sim: &Simulation,
    shift: Option<(usize, f64)>,
) -> Result<Estimate, NoiseError> {
    let b = circuit.check_call(inputs, params)?;
    if circuit.num_inputs() > 0 && b != batch {
        return Err(QuantumError::InputShape {
            n_inputs: circuit.num_inputs(),
            len: inputs.len(),
        }
        .into());
    }
    if let Some((g, d)) = shift {
        if g >= circuit.primitives().len() || !d.is_finite() {
            return Err(NoiseError::Invalid(format!(
                "shift of gate {g} by {d}: the circuit has {} gates and the shift must be finite",
                circuit.primitives().len()
            )));
        }
    }
    let job = Job {
        c: circuit,
        params,
        inputs,
        batch,
        model,
        sim,
        shift,
    };
    match sim.method() {
        Method::DensityMatrix => density::run(&job),
        Method::Trajectories(t) => trajectory::run(&job, t),
    }
}

/// Noisy **h** (`[batch, K]` row-major), the values of [`estimate`].
pub fn expectations(
    circuit: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
    model: &NoiseModel,
    sim: &Simulation,
) -> Result<Vec<f64>, NoiseError> {
    Ok(estimate(circuit, params, inputs, batch, model, sim)?.values)
}

/// One checked call of [`estimate`], as the simulators receive it.
pub(crate) struct Job<'a> {
    pub c: &'a Circuit,
    pub params: &'a [f64],
    pub inputs: &'a [f64],
    pub batch: usize,
    pub model: &'a NoiseModel,
    pub sim: &'a Simulation,
    /// Offset of one gate's angle (gate index, δ), for the parameter-shift rule.
    pub shift: Option<(usize, f64)>,
}

impl Job<'_> {
    /// Row `i` of the inputs (empty when the circuit reads none).
    pub fn row(&self, i: usize) -> &[f64] {
        let ni = self.c.num_inputs();
        &self.inputs[i * ni..(i + 1) * ni]
    }

    /// The bound gate list of row `i`, with the job's shift applied.
    pub fn gates(&self, i: usize) -> Vec<(Gate, f64)> {
        let mut g = bound_gates(self.c, self.params, self.row(i));
        if let Some((j, d)) = self.shift {
            g[j].1 += d;
        }
        g
    }
}

/// The gate list with every angle evaluated for `params` and one row `x`.
pub(crate) fn bound_gates(c: &Circuit, params: &[f64], x: &[f64]) -> Vec<(Gate, f64)> {
    c.primitives()
        .iter()
        .map(|g| (*g, g.angle().map_or(0.0, |a| a.value(params, x))))
        .collect()
}
