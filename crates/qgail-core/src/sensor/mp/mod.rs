//! Multi-parameter sensing: estimate the frequency ω and the noise rate η at once.
//!
//! **Which parameters, and why.** η is the dephasing rate of eq 34 (for the emission model,
//! eq 37, the rate γ+). It is physically meaningful (a sensor that also reports its own
//! decoherence rate, which an ω estimate must know to be calibrated) and well conditioned:
//! ω rotates the Bloch vector about the field (∂ωρ is tangent to the sphere of constant
//! purity) while η shortens it (∂ηρ mostly radial), so the two SLDs are close to orthogonal
//! and the off-diagonal of the QFI matrix is small against the diagonal; at T = 5 the two
//! diagonal entries are of the same order (≈ 10–20), so W = I weighs them comparably. (The
//! field's direction would be a second *rotation* parameter whose information competes with
//! ω's for the same coherence, and vanishes for a state along the field.)
//!
//! - [`params`]: which parameters a task estimates ([`Params`]) and the weights `W`.
//! - [`fisher`]: the SLD quantum Fisher information matrix `F`, the bound `Tr(W F⁻¹)` and its
//!   derivatives with respect to `(ρ, ∂ωρ, ∂ηρ)` (derivation there and in `../notes.md`).
//! - [`measure`]: the classical Fisher information of fixed projective measurements.
//! - [`task`]: [`MpSensor`], the exact `(ρ, ∂ωρ, ∂ηρ)` of a control sequence and the adjoint
//!   gradient of `Tr(W F⁻¹)`.
//! - [`grape`]: GRAPE minimising `Tr(W F⁻¹)` ([`grape_mp`]).
//!
//! With one parameter (ω) every figure reduces to the existing one: `F` is the 1×1 QFI and
//! `1/Tr(W F⁻¹) = F/W`, so the environment's multi-parameter reward (`../env.rs`), written in
//! terms of the effective information `1/Tr(W F⁻¹)`, is eq 33 itself.

pub mod fisher;
pub mod grape;
pub mod measure;
pub mod params;
pub mod task;

/// The real matrix type of the Fisher information matrices.
pub use nalgebra::DMatrix;

pub use fisher::{qfi_matrix, weighted_bound, FisherMatrix};
pub use grape::{grape_mp, MpGrapeResult};
pub use measure::{classical_fisher, Measurement};
pub use params::{Param, Params};
pub use task::MpSensor;
