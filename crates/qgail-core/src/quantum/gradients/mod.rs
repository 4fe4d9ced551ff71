//! Gradients a quantum device could compute: the parameter-shift rule (eq 21) on an
//! independent gate-by-gate simulator ([`shift`]) and finite-shot estimates ([`shots`]).
//! The simulator's own adjoint gradient is [`super::batch::vjp`].

pub mod shift;
pub mod shots;
