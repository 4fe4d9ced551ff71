//! Plain, readable simulators: the oracles of the optimised kernels' tests.
//!
//! - [`state`]: one state vector, primitive gate by primitive gate (the engine of the
//!   parameter-shift rule and of shots);
//! - [`textbook`]: the circuit's gates as built, each as its dense matrix from its
//!   definition (the oracle of the lowering onto primitives);
//! - [`adjoint_ref`]: the adjoint-method VJP written out on [`state`] (derivation in
//!   `../adjoint.md`).

pub mod adjoint_ref;
pub mod state;
pub mod textbook;
