//! A forward pass kept for the adjoint sweep of the same batch (PennyLane's state-cache
//! pattern). Training differentiates every forward it runs, and the adjoint VJP's first
//! half is that forward again: with a [`Record`] from [`super::batch::forward_recorded`],
//! [`super::batch::vjp_recorded`] starts from the kept states and runs only the reverse
//! sweep. The reverse sweep reads exactly what the recomputed forward would have left, so
//! the gradients are the same bits either way (a test in `batch.rs`).
//!
//! What is kept, per chunk of [`super::batch::CHUNK`] samples: for the product-state kernel
//! each sample's Bloch vectors and encoding half-angles (a few hundred bytes); for the lane
//! kernel each group's ψ, stage checkpoints, block matrices and half-angles, which grows as
//! 2^n · stages. Above [`RECORD_MAX_BYTES`] nothing is kept and the VJP recomputes; the
//! scalar kernel (above `LANES_MAX_QUBITS` qubits) never keeps anything.

use super::batch::Kernel;
use super::kernels::lanes_chunk::LanesRecord;

/// The most memory one record may hold. At 8 qubits and ten layers a batch of 500 needs
/// about 45 MB; above the limit the backward pass recomputes the forward instead.
pub const RECORD_MAX_BYTES: usize = 64 << 20;

/// One chunk's kept forward state.
pub(in crate::quantum) enum ChunkRecord {
    /// Product kernel: per sample its qubits' Bloch vectors and its prefix half-angles.
    Product {
        bloch: Vec<[f64; 3]>,
        cs: Vec<(f64, f64)>,
    },
    /// Lane kernel: one record per group of lanes.
    Lanes(Vec<LanesRecord>),
}

/// A forward pass of one batch, kept for its VJP.
pub struct Record {
    pub(in crate::quantum) kernel: Kernel,
    pub(in crate::quantum) params: Vec<f64>,
    pub(in crate::quantum) inputs: Vec<f64>,
    pub(in crate::quantum) out: Vec<f64>,
    pub(in crate::quantum) chunks: Vec<ChunkRecord>,
}

impl Record {
    /// Whether this is the record of a forward pass on exactly these parameters and inputs
    /// (a caller that changed either in between must recompute).
    pub fn matches(&self, params: &[f64], inputs: &[f64]) -> bool {
        self.params == params && self.inputs == inputs
    }

    /// **h** of the recorded pass, `[batch, K]`.
    pub fn out(&self) -> &[f64] {
        &self.out
    }
}

impl std::fmt::Debug for Record {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Record")
            .field("kernel", &self.kernel)
            .field("params", &self.params.len())
            .field("inputs", &self.inputs.len())
            .field("chunks", &self.chunks.len())
            .finish()
    }
}
