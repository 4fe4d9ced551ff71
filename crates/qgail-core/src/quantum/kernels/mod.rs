//! The optimised simulator kernels behind [`super::batch`], each checked in its tests
//! against the plain references of [`super::reference`]:
//!
//! - [`compile`] and [`prepared`]: a circuit compiled once into fused gate sweeps, and the
//!   scratch state of one worker;
//! - [`product`]: circuits that never entangle, qubit by qubit ([`product_terms`]: the
//!   observables' Pauli supports it reads);
//! - [`lanes`] and `lanes_*`: W samples at a time in SIMD lanes (the default up to
//!   [`LANES_MAX_QUBITS`] qubits);
//! - [`scalar`]: one sample at a time, above that size;
//! - [`pool`]: each worker thread's buffers, kept between calls;
//! - [`trig`]: a fast `sin_cos` for the encoding angles.

pub(crate) mod compile;
pub mod lanes;
pub(crate) mod lanes_block;
pub(crate) mod lanes_chunk;
pub(crate) mod lanes_ops;
pub(crate) mod lanes_sweep;
pub(crate) mod pool;
pub(crate) mod prepared;
pub(crate) mod prepared_cache;
pub(crate) mod product;
pub(crate) mod product_terms;
pub(crate) mod scalar;
pub mod trig;

/// Up to this many qubits the lane kernel is used; above it the state no longer fits the
/// caches W times over and the scalar kernel (W× less scratch memory) is faster.
pub const LANES_MAX_QUBITS: usize = 12;
