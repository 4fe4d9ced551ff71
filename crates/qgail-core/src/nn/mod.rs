//! Classical networks on candle: MLPs, seeded initialisation, optimizers and clipping,
//! safetensors checkpoints.
//!
//! - [`mlp`]: multi-layer perceptrons (eq 8, 10) with configurable widths and activations,
//!   initialised from qgail's seeded RNG ([`crate::rng`]), never from candle's unseeded one.
//! - [`init`]: seeded layer initialisation (PyTorch uniform, scaled uniform, orthogonal).
//! - [`optim`]: Adam (weight decay 0 unless asked; f64 or native-dtype arithmetic) per
//!   parameter group, per-group global-norm and element-wise value clipping, gradient-norm
//!   reporting, optimizer state as named tensors for checkpoints.
//! - [`dense`]: one layer `σ(x Wᵀ + b)` as a single op (forward and backward), beside its
//!   f64 reference.
//! - [`tanh`]: the hidden layers' tanh as one op with a vectorised kernel and a fused
//!   backward pass, beside its f64 reference.
//! - [`checkpoint`]: named tensors to and from safetensors files, written atomically.

pub mod checkpoint;
pub mod dense;
pub mod init;
pub mod mlp;
pub mod optim;
pub mod tanh;

pub use checkpoint::{
    load_checkpoint, load_mlp_checkpoint, save_checkpoint, Checkpoint, CheckpointError,
};
pub use mlp::{Activation, Init, Mlp, MlpConfig, NnError};
pub use optim::{Adam, AdamConfig, GroupOptimizer, GroupStats, OptimError, ParamGroup, Precision};
