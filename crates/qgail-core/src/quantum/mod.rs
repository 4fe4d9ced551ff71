//! Batched state-vector simulator of the paper's variational circuit (eq 1–5, 21).
//!
//! - [`AnsatzConfig`] builds the paper's ansatz (variational layers eq 3, encoding layers
//!   eq 4, data re-uploading eq 2) into a validated [`Circuit`]; [`Circuit::from_gates`]
//!   accepts any gate list (RX, RY, RZ, H, X, CZ, CNOT, RZZ, and PennyLane's `Rot`,
//!   `PhaseShift`, Y, Z, S, T, CRX, CRY, CRZ, `IsingXX`, `IsingYY`, one- and two-qubit
//!   unitaries, which [`lower`] rewrites onto the first ones exactly, up to a global phase).
//! - [`batch::forward`] evaluates **h** = (⟨O_1⟩, …, ⟨O_K⟩) for a batch of inputs in f64,
//!   in parallel over samples; [`batch::vjp`] is the adjoint-method vector–Jacobian product
//!   with respect to the parameters *and* the inputs (derivation in `adjoint.md`). Both run
//!   8 samples at a time in SIMD lanes ([`lanes`]).
//! - [`gradients`]: the parameter-shift rule (eq 21) on an independent gate-by-gate
//!   simulator, and the finite-shot estimates.
//! - [`kernels`]: the optimised kernels behind `batch`; [`reference`]: the plain simulators
//!   that are their tests' oracles.
//! - [`op::expectations`] puts the circuit inside a candle graph.
//! - [`spec::CircuitSpec`] is the JSON/TOML description used by `qgail circuit eval`
//!   (format documented in `docs/circuit-spec.md`), [`qasm`] the OpenQASM 2.0 export.
//!
//! Conventions: qubit 0 is the least significant bit of a basis index; rotations are
//! `R_P(θ) = exp(−iθP/2)`; gates written "RX·RY·RZ" are applied in that order (RX first),
//! as in the figures and the peer scripts.

pub mod ansatz;
pub mod batch;
pub mod circuit;
pub mod flops;
pub mod gates;
pub mod gradients;
pub mod jacobian;
pub mod kernels;
pub mod lower;
pub mod observable;
pub mod op;
pub mod qasm;
pub mod record;
pub mod reference;
pub mod spec;
mod spec_gate;
pub mod unitary;

pub use gradients::{shift, shots};
pub use kernels::{lanes, trig};
pub use reference::{adjoint_ref, state, textbook};

pub use ansatz::{AnsatzConfig, Convention, EntanglerKind, Topology};
pub use batch::Vjp;
pub use circuit::{Circuit, GroupRange};
pub use gates::{Angle, Axis, Fixed1, Gate, Scale};
pub use jacobian::{jacobian, Jacobian};
pub use observable::{Observable, PauliString};
pub use op::{expectations, expectations_with, GradMethod};

/// Largest supported qubit count.
pub const MAX_QUBITS: usize = 20;

/// Errors from building or evaluating a circuit. Messages name the offending field.
#[derive(Debug, thiserror::Error)]
pub enum QuantumError {
    #[error("qubits = {n} is out of range: qgail simulates 1 ≤ n ≤ 20 qubits (n = {n} would need {need} per state vector per sample)")]
    Qubits { n: usize, need: String },
    #[error("layers = {0} is out of range (need at least 1)")]
    Layers(usize),
    #[error("wrong parameter count: the circuit has {expected} parameters but {got} were given")]
    ParamCount { expected: usize, got: usize },
    #[error("inputs: expected rows of {n_inputs} values, got {len} values in total")]
    InputShape { n_inputs: usize, len: usize },
    #[error("{what} is not a finite number")]
    NonFinite { what: String },
    #[error("observable `{text}`: {why}")]
    Observable { text: String, why: String },
    #[error("{0}")]
    Invalid(String),
}

impl From<QuantumError> for candle_core::Error {
    fn from(e: QuantumError) -> Self {
        candle_core::Error::Msg(e.to_string())
    }
}
