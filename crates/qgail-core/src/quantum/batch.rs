//! Fast batched kernels: forward expectations and the adjoint vector–Jacobian product.
//!
//! Per batch ([`Prepared`]): the constant suffix matrix of every fused single-qubit block,
//! the constant diagonals of CZ/RZZ stages (±1 signs for pure CZ), and for the adjoint
//! sweep the linear maps that carry the 3-vector τ across the constant suffixes (see
//! `adjoint.md`). Per sample: only the encoding gates' sines and cosines, one 2×2
//! product per block, and the state sweeps. Samples are processed in fixed chunks of
//! [`CHUNK`] on rayon; scratch buffers are reused across the chunks of one worker, but
//! every chunk has its own parameter-gradient partial, summed in chunk order, so results
//! do not depend on the thread count.
//!
//! Kernels ([`Kernel`]): [`super::kernels::product`] for product-state circuits,
//! [`super::kernels::lanes_chunk`] (W samples in SIMD lanes) up to [`LANES_MAX_QUBITS`] qubits, and
//! [`super::kernels::scalar`] above. Their oracle in the tests is [`super::reference::adjoint_ref`].

use num_complex::Complex64 as C64;
use rayon::prelude::*;

use super::circuit::Circuit;
use super::kernels::lanes::W;
use super::kernels::lanes_chunk::{forward_chunk, vjp_chunk, Lanes};
use super::kernels::pool::{Buffers, Partials};
pub use super::kernels::prepared::Prepared;
use super::kernels::{product, scalar};
use super::record::{ChunkRecord, Record, RECORD_MAX_BYTES};
use super::QuantumError;

/// Samples per rayon task.
pub const CHUNK: usize = 32;

fn check(c: &Circuit, params: &[f64], inputs: &[f64], batch: usize) -> Result<(), QuantumError> {
    let b = c.check_call(inputs, params)?;
    if c.num_inputs() > 0 && b != batch {
        return Err(QuantumError::InputShape {
            n_inputs: c.num_inputs(),
            len: inputs.len(),
        });
    }
    Ok(())
}

fn row(inputs: &[f64], ni: usize, i: usize) -> &[f64] {
    &inputs[i * ni..(i + 1) * ni]
}

/// Which implementation of the sweeps runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// One sample at a time, stage by stage from |0…0⟩ (the default above
    /// [`LANES_MAX_QUBITS`] qubits).
    Scalar,
    /// [`super::kernels::lanes::W`] samples at a time in SIMD lanes (the default up to
    /// [`LANES_MAX_QUBITS`] qubits).
    Lanes,
    /// Bloch vectors, for circuits whose state is a product state (the default for them;
    /// on any other circuit it falls back to [`Kernel::auto`]'s choice).
    Product,
}

/// The requested kernel, or the default where it does not apply.
fn valid(kernel: Kernel, c: &Circuit) -> Kernel {
    match kernel {
        Kernel::Product if !c.schedule().is_product() => Kernel::auto(c),
        k => k,
    }
}

/// A worker's reusable buffers (kept by its thread between calls: [`super::kernels::pool`]).
fn buffers(kernel: Kernel, p: &Prepared) -> Buffers {
    Buffers::take(p, kernel == Kernel::Lanes)
}

pub use super::kernels::LANES_MAX_QUBITS;

impl Kernel {
    /// The default kernel for a circuit.
    pub fn auto(c: &Circuit) -> Self {
        if c.schedule().is_product() {
            Kernel::Product
        } else if c.num_qubits() <= LANES_MAX_QUBITS {
            Kernel::Lanes
        } else {
            Kernel::Scalar
        }
    }
}

/// **h** for a batch: `inputs` is `[batch, n_inputs]`, `out` is `[batch, K]` (row-major).
pub fn forward(
    c: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
    out: &mut [f64],
) -> Result<(), QuantumError> {
    forward_with(Kernel::auto(c), c, params, inputs, batch, out)
}

/// [`forward`] with a chosen kernel.
pub fn forward_with(
    kernel: Kernel,
    c: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
    out: &mut [f64],
) -> Result<(), QuantumError> {
    forward_impl(kernel, c, params, inputs, batch, out, false).map(|_| ())
}

/// [`forward`], keeping what the adjoint sweep of this batch reads ([`super::record`]):
/// `None` where nothing is kept (the scalar kernel, or a record above
/// [`super::record::RECORD_MAX_BYTES`]); [`vjp_recorded`] then recomputes.
pub fn forward_recorded(
    c: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
    out: &mut [f64],
) -> Result<Option<Record>, QuantumError> {
    let kernel = valid(Kernel::auto(c), c);
    let keep = match kernel {
        Kernel::Scalar => false,
        Kernel::Product => true,
        Kernel::Lanes => {
            let groups = batch.div_ceil(W) + batch.div_ceil(CHUNK);
            let per = Lanes::record_bytes(c.num_qubits(), c.schedule().stages.len());
            groups.saturating_mul(per) <= RECORD_MAX_BYTES
        }
    };
    let chunks = forward_impl(kernel, c, params, inputs, batch, out, keep)?;
    Ok(keep.then(|| Record {
        kernel,
        params: params.to_vec(),
        inputs: inputs.to_vec(),
        out: out.to_vec(),
        chunks: chunks.into_iter().flatten().collect(),
    }))
}

/// The forward sweep; with `keep`, each chunk's record (product and lane kernels).
fn forward_impl(
    kernel: Kernel,
    c: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
    out: &mut [f64],
    keep: bool,
) -> Result<Vec<Option<ChunkRecord>>, QuantumError> {
    check(c, params, inputs, batch)?;
    let (ni, k) = (c.num_inputs(), c.num_outputs());
    assert_eq!(out.len(), batch * k, "output buffer");
    let kernel = valid(kernel, c);
    let p = Prepared::new(c, params);
    let records = out
        .par_chunks_mut(CHUNK * k)
        .enumerate()
        .map_init(
            || buffers(kernel, &p),
            |b, (ci, oc)| {
                let (s, ls) = b.parts();
                if let Some(ls) = ls {
                    let mut groups = keep.then(Vec::new);
                    forward_chunk(&p, s, ls, inputs, ci * CHUNK, oc, groups.as_mut());
                    return groups.map(ChunkRecord::Lanes);
                }
                let mut kept =
                    (keep && kernel == Kernel::Product).then(|| (Vec::new(), Vec::new()));
                for (j, h) in oc.chunks_mut(k).enumerate() {
                    let x = row(inputs, ni, ci * CHUNK + j);
                    match kernel {
                        Kernel::Product => product::forward_one(&p, s, x, h),
                        _ => scalar::forward_one(&p, s, x, h),
                    }
                    if let Some((bloch, cs)) = kept.as_mut() {
                        bloch.extend_from_slice(&s.bloch);
                        cs.extend_from_slice(&s.cs);
                    }
                }
                kept.map(|(bloch, cs)| ChunkRecord::Product { bloch, cs })
            },
        )
        .collect();
    Ok(records)
}

/// What a batched vector–Jacobian product returns (every VJP in the simulator: adjoint,
/// parameter shift, shots).
#[derive(Clone, Debug, PartialEq)]
pub struct Vjp {
    /// **h**, `[batch, K]`.
    pub out: Vec<f64>,
    /// ∂L/∂params summed over the batch, `[P]`.
    pub dparams: Vec<f64>,
    /// ∂L/∂inputs, `[batch, n_inputs]`.
    pub dinputs: Vec<f64>,
}

impl Vjp {
    /// Zeroed buffers for `batch` samples of `c`.
    pub fn zeros(c: &Circuit, batch: usize) -> Self {
        Self {
            out: vec![0.0; batch * c.num_outputs()],
            dparams: vec![0.0; c.num_params()],
            dinputs: vec![0.0; batch * c.num_inputs()],
        }
    }
}

/// Forward and adjoint VJP. `cot` is `[batch, K]` (∂L/∂h); returns **h**, ∂L/∂params
/// (summed over the batch) and ∂L/∂inputs.
pub fn vjp(
    c: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
    cot: &[f64],
) -> Result<Vjp, QuantumError> {
    vjp_with(Kernel::auto(c), c, params, inputs, batch, cot)
}

/// [`vjp`] with a chosen kernel.
pub fn vjp_with(
    kernel: Kernel,
    c: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
    cot: &[f64],
) -> Result<Vjp, QuantumError> {
    vjp_impl(kernel, c, params, inputs, batch, cot, None)
}

/// [`vjp`] after [`forward_recorded`] on the same circuit: the reverse sweep only, from the
/// kept states, with the same result bit for bit. A record of other parameters or inputs
/// ([`Record::matches`]) is an error.
pub fn vjp_recorded(
    c: &Circuit,
    record: Record,
    batch: usize,
    cot: &[f64],
) -> Result<Vjp, QuantumError> {
    let (params, inputs) = (record.params.clone(), record.inputs.clone());
    vjp_impl(record.kernel, c, &params, &inputs, batch, cot, Some(record))
}

fn vjp_impl(
    kernel: Kernel,
    c: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
    cot: &[f64],
    record: Option<Record>,
) -> Result<Vjp, QuantumError> {
    check(c, params, inputs, batch)?;
    let (ni, k, np) = (c.num_inputs(), c.num_outputs(), c.num_params());
    if cot.len() != batch * k {
        return Err(QuantumError::Invalid(format!(
            "cotangent: expected {batch} × {k} values, got {}",
            cot.len()
        )));
    }
    if let Some(i) = cot.iter().position(|v| !v.is_finite()) {
        return Err(QuantumError::NonFinite {
            what: format!("cotangent {i}"),
        });
    }
    let mut r = Vjp::zeros(c, batch);
    let (out, dinputs) = (&mut r.out, &mut r.dinputs);
    let p = Prepared::new(c, params);
    let n_chunks = batch.div_ceil(CHUNK);
    let mut din_chunks: Vec<&mut [f64]> = if ni == 0 {
        (0..n_chunks).map(|_| &mut [][..]).collect()
    } else {
        dinputs.chunks_mut(CHUNK * ni).collect()
    };
    din_chunks.truncate(n_chunks);
    let kernel = valid(kernel, c);
    let (recorded_out, chunk_records) = match record {
        Some(rec) => {
            if rec.kernel != kernel || rec.chunks.len() != n_chunks || rec.out.len() != batch * k {
                return Err(QuantumError::Invalid(
                    "a recorded forward pass of another batch or circuit".into(),
                ));
            }
            (Some(rec.out), rec.chunks.into_iter().map(Some).collect())
        }
        None => (None, (0..n_chunks).map(|_| None).collect::<Vec<_>>()),
    };
    // Each chunk's slot: its parameter-gradient partial, then (lane kernel) its Σλ as
    // (re, im) pairs.
    let dim = if kernel == Kernel::Lanes {
        1 << c.num_qubits()
    } else {
        0
    };
    let stride = (np + 2 * dim).max(1); // par_chunks_mut needs a length of at least 1
    let mut partials = Partials::take(n_chunks * stride);
    out.par_chunks_mut(CHUNK * k)
        .zip(din_chunks.into_par_iter())
        .zip(partials.as_mut_slice().par_chunks_mut(stride))
        .zip(chunk_records.into_par_iter())
        .enumerate()
        .for_each_init(
            || buffers(kernel, &p),
            |b, (ci, (((oc, dc), slot), mut rec))| {
                let (s, ls) = b.parts();
                s.reset();
                if let Some(ls) = ls {
                    let groups = match rec.as_mut() {
                        Some(ChunkRecord::Lanes(g)) => Some(&mut g[..]),
                        _ => None,
                    };
                    vjp_chunk(&p, s, ls, inputs, cot, ci * CHUNK, oc, dc, groups);
                } else {
                    for (j, h) in oc.chunks_mut(k).enumerate() {
                        let i = ci * CHUNK + j;
                        let x = row(inputs, ni, i);
                        let di = if ni == 0 {
                            &mut [][..]
                        } else {
                            &mut dc[j * ni..(j + 1) * ni]
                        };
                        di.fill(0.0);
                        let w = &cot[i * k..(i + 1) * k];
                        if kernel == Kernel::Product {
                            match &rec {
                                Some(ChunkRecord::Product { bloch, cs }) => {
                                    let (n, m) = (s.bloch.len(), s.cs.len());
                                    s.bloch.copy_from_slice(&bloch[j * n..(j + 1) * n]);
                                    s.cs.copy_from_slice(&cs[j * m..(j + 1) * m]);
                                }
                                _ => product::forward_one(&p, s, x, h),
                            }
                            product::backward_one(&p, s, x, w, di);
                        } else {
                            scalar::forward_one(&p, s, x, h);
                            scalar::backward_one(&p, s, x, w, di);
                        }
                    }
                }
                p.suffix_grads(s);
                let (dp, lam) = slot.split_at_mut(np);
                dp.copy_from_slice(&s.dparams);
                for (d, v) in lam.chunks_exact_mut(2).zip(&s.lam_sum) {
                    (d[0], d[1]) = (v.re, v.im);
                }
            },
        );
    // The partials summed in chunk order: the same sums with any thread count.
    let mut lam_sum = vec![C64::new(0.0, 0.0); dim];
    for slot in partials.as_slice().chunks_exact(stride) {
        let (dp, lam) = slot.split_at(np);
        r.dparams.iter_mut().zip(dp).for_each(|(d, v)| *d += v);
        for (a, v) in lam_sum.iter_mut().zip(lam.chunks_exact(2)) {
            *a += C64::new(v[0], v[1]);
        }
    }
    drop(partials);
    if let Some(out) = recorded_out {
        r.out = out;
    }
    if dim > 0 && c.schedule().const_prefix > 0 {
        let part = scalar::const_prefix_grads(&p, lam_sum);
        r.dparams.iter_mut().zip(part).for_each(|(d, v)| *d += v);
    }
    debug_assert_eq!(r.dparams.len(), np);
    Ok(r)
}
