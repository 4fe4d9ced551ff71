//! Plain, readable simulators: the oracles of the optimised kernels' tests.
//!
//! - [`state`]: one state vector, gate by gate;
//! - [`adjoint_ref`]: the adjoint-method VJP written out on it (derivation in
//!   `../adjoint.md`).

pub mod adjoint_ref;
pub mod state;
