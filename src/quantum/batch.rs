//! Fast batched kernels: forward expectations and the adjoint vector–Jacobian product.
//!
//! Per batch ([`Prepared`]): the constant suffix matrix of every fused single-qubit block,
//! the constant diagonals of CZ/RZZ layers (±1 signs for pure CZ), and for the adjoint
//! sweep the linear maps that carry the 3-vector τ across the constant suffixes (see
//! `adjoint.md`). Per sample: only the encoding gates' sines and cosines, one 2×2
//! product per block, and the state sweeps. Samples are processed in fixed chunks of
//! [`CHUNK`] on rayon, each chunk with its own scratch buffers; per-chunk parameter
//! gradients are summed in chunk order, so results do not depend on the thread count.

use num_complex::Complex64 as C64;
use rayon::prelude::*;

use super::circuit::{Block, Circuit};
use super::gates::{dagger, Angle, M2};
pub use super::prepared::Prepared;
use super::prepared::{block_matrix, diag_phases, prefix_grads, PrepDiag, Scratch};
use super::QuantumError;

/// Samples per rayon task.
pub const CHUNK: usize = 32;

#[inline]
fn apply_u(psi: &mut [C64], q: usize, m: &M2) {
    super::gates::apply_1q(psi, q, m)
}

/// Forward sweep of one sample into `s.psi`; writes **h** into `h`.
fn forward_one(p: &Prepared, s: &mut Scratch, inputs: &[f64], h: &mut [f64]) {
    let c = p.circuit;
    let n = c.num_qubits();
    s.psi.fill(C64::new(0.0, 0.0));
    s.psi[0] = C64::new(1.0, 0.0);
    for (bi, b) in c.blocks.iter().enumerate() {
        match b {
            Block::Single {
                q,
                ops,
                split,
                slot,
                prefix_slot,
            } => {
                let u = block_matrix(
                    p,
                    ops,
                    *split,
                    *slot,
                    inputs,
                    &mut s.cs[*prefix_slot..*prefix_slot + *split],
                );
                s.us[*slot] = u;
                apply_u(&mut s.psi, *q, &u);
            }
            Block::Diag { cz, zz, .. } => match &p.diags[bi] {
                PrepDiag::Signs(d) => s.psi.iter_mut().zip(d).for_each(|(v, d)| *v *= *d),
                PrepDiag::Phases(d) => s.psi.iter_mut().zip(d).for_each(|(v, d)| *v *= *d),
                _ => {
                    diag_phases(n, cz, zz, p.params, inputs, &mut s.tmp);
                    s.psi.iter_mut().zip(&s.tmp).for_each(|(v, d)| *v *= *d);
                }
            },
            Block::Cnot(ctl, t) => cnot(&mut s.psi, *ctl, *t),
        }
    }
    match &c.obs_diag {
        Some(d) => {
            for (hk, dk) in h.iter_mut().zip(d) {
                *hk = s.psi.iter().zip(dk).map(|(a, w)| a.norm_sqr() * w).sum();
            }
        }
        None => {
            for (hk, o) in h.iter_mut().zip(c.observables()) {
                *hk = o.expectation(&s.psi);
            }
        }
    }
}

pub(super) fn cnot(psi: &mut [C64], ctl: usize, t: usize) {
    for x in 0..psi.len() {
        if (x >> ctl) & 1 == 1 && (x >> t) & 1 == 0 {
            psi.swap(x, x | (1 << t));
        }
    }
}

/// Adjoint sweep of one sample after `forward_one`; `cot` is ∂L/∂h for this sample.
fn backward_one(p: &Prepared, s: &mut Scratch, inputs: &[f64], cot: &[f64], dinputs: &mut [f64]) {
    let c = p.circuit;
    let n = c.num_qubits();
    // λ = O_c ψ with O_c = Σ_k cot_k O_k.
    match &c.obs_diag {
        Some(d) => {
            s.wdiag.fill(0.0);
            for (ck, dk) in cot.iter().zip(d) {
                if *ck != 0.0 {
                    s.wdiag.iter_mut().zip(dk).for_each(|(w, v)| *w += ck * v);
                }
            }
            for ((l, a), w) in s.lam.iter_mut().zip(&s.psi).zip(&s.wdiag) {
                *l = a * w;
            }
        }
        None => {
            s.lam.fill(C64::new(0.0, 0.0));
            for (ck, o) in cot.iter().zip(c.observables()) {
                for (coef, ps) in &o.terms {
                    ps.apply_add(ck * coef, &s.psi, &mut s.lam);
                }
            }
        }
    }
    for (bi, b) in c.blocks.iter().enumerate().rev() {
        match b {
            Block::Single {
                q,
                ops,
                split,
                slot,
                prefix_slot,
            } => {
                let ud = dagger(&s.us[*slot]);
                let tau = single_back(&mut s.psi, &mut s.lam, *q, &ud);
                let ts = &mut s.tau_sum[*slot];
                ts[0] += tau[0];
                ts[1] += tau[1];
                ts[2] += tau[2];
                if *split > 0 {
                    let cs = &s.cs[*prefix_slot..*prefix_slot + *split];
                    prefix_grads(
                        p,
                        ops,
                        *split,
                        *slot,
                        cs,
                        tau,
                        inputs,
                        &mut s.dparams,
                        dinputs,
                    );
                }
            }
            Block::Diag { cz, zz, .. } => {
                for &(a, bq, angle) in zz {
                    if matches!(angle, Angle::Const(_)) {
                        continue;
                    }
                    let g: f64 = s
                        .lam
                        .iter()
                        .zip(&s.psi)
                        .enumerate()
                        .map(|(x, (l, v))| {
                            let im = (l.conj() * v).im;
                            if ((x >> a) ^ (x >> bq)) & 1 == 0 {
                                im
                            } else {
                                -im
                            }
                        })
                        .sum();
                    angle.accumulate(g, p.params, inputs, &mut s.dparams, dinputs);
                }
                match &p.diags[bi] {
                    PrepDiag::Signs(d) => {
                        s.psi.iter_mut().zip(d).for_each(|(v, d)| *v *= *d);
                        s.lam.iter_mut().zip(d).for_each(|(v, d)| *v *= *d);
                    }
                    PrepDiag::Phases(d) => {
                        s.psi.iter_mut().zip(d).for_each(|(v, d)| *v *= d.conj());
                        s.lam.iter_mut().zip(d).for_each(|(v, d)| *v *= d.conj());
                    }
                    _ => {
                        diag_phases(n, cz, zz, p.params, inputs, &mut s.tmp);
                        s.psi
                            .iter_mut()
                            .zip(&s.tmp)
                            .for_each(|(v, d)| *v *= d.conj());
                        s.lam
                            .iter_mut()
                            .zip(&s.tmp)
                            .for_each(|(v, d)| *v *= d.conj());
                    }
                }
            }
            Block::Cnot(ctl, t) => {
                cnot(&mut s.psi, *ctl, *t);
                cnot(&mut s.lam, *ctl, *t);
            }
        }
    }
}

/// One pass over qubit `q`'s amplitude pairs: τ_P = Im⟨λ|P_q|ψ⟩ for P = X, Y, Z, then
/// ψ ← U†ψ, λ ← U†λ.
#[inline]
fn single_back(psi: &mut [C64], lam: &mut [C64], q: usize, ud: &M2) -> [f64; 3] {
    let stride = 1usize << q;
    let dim = psi.len();
    let (mut tx, mut ty, mut tz) = (0.0, 0.0, 0.0);
    let mut base = 0;
    while base < dim {
        for i0 in base..base + stride {
            let i1 = i0 + stride;
            let (p0, p1, l0, l1) = (psi[i0], psi[i1], lam[i0], lam[i1]);
            let a = l0.conj() * p1;
            let b = l1.conj() * p0;
            tx += a.im + b.im;
            ty += b.re - a.re;
            tz += (l0.re * p0.im - l0.im * p0.re) - (l1.re * p1.im - l1.im * p1.re);
            psi[i0] = ud[0] * p0 + ud[1] * p1;
            psi[i1] = ud[2] * p0 + ud[3] * p1;
            lam[i0] = ud[0] * l0 + ud[1] * l1;
            lam[i1] = ud[2] * l0 + ud[3] * l1;
        }
        base += 2 * stride;
    }
    [tx, ty, tz]
}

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
    /// One sample at a time (the plain reference of the fused sweeps).
    Scalar,
    /// [`super::lanes::W`] samples at a time in SIMD lanes (the default up to
    /// [`LANES_MAX_QUBITS`] qubits).
    Lanes,
}

/// Up to this many qubits the lane kernel is used; above it the state no longer fits the
/// caches W times over and the scalar kernel (W× less scratch memory) is faster.
pub const LANES_MAX_QUBITS: usize = 12;

impl Kernel {
    /// The default kernel for a circuit.
    pub fn auto(c: &Circuit) -> Self {
        if c.num_qubits() <= LANES_MAX_QUBITS {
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
    check(c, params, inputs, batch)?;
    let (ni, k) = (c.num_inputs(), c.num_outputs());
    assert_eq!(out.len(), batch * k, "output buffer");
    let p = Prepared::new(c, params);
    out.par_chunks_mut(CHUNK * k)
        .enumerate()
        .for_each(|(ci, oc)| {
            let mut s = Scratch::new(c);
            if kernel == Kernel::Lanes {
                let mut ls = super::lanes::Lanes::new(&p);
                super::lanes::forward_chunk(&p, &mut s, &mut ls, inputs, ci * CHUNK, oc);
                return;
            }
            for (j, h) in oc.chunks_mut(k).enumerate() {
                forward_one(&p, &mut s, row(inputs, ni, ci * CHUNK + j), h);
            }
        });
    Ok(())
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
    check(c, params, inputs, batch)?;
    let (ni, k, np) = (c.num_inputs(), c.num_outputs(), c.num_params());
    if cot.len() != batch * k {
        return Err(QuantumError::Invalid(format!(
            "cotangent: expected {batch} × {k} values, got {}",
            cot.len()
        )));
    }
    let mut r = Vjp::zeros(c, batch);
    let (out, dinputs) = (&mut r.out, &mut r.dinputs);
    if let Some(i) = cot.iter().position(|v| !v.is_finite()) {
        return Err(QuantumError::NonFinite {
            what: format!("cotangent {i}"),
        });
    }
    let p = Prepared::new(c, params);
    let n_chunks = batch.div_ceil(CHUNK);
    let mut din_chunks: Vec<&mut [f64]> = if ni == 0 {
        (0..n_chunks).map(|_| &mut [][..]).collect()
    } else {
        dinputs.chunks_mut(CHUNK * ni).collect()
    };
    din_chunks.truncate(n_chunks);
    let partials: Vec<Vec<f64>> = out
        .par_chunks_mut(CHUNK * k)
        .zip(din_chunks.into_par_iter())
        .enumerate()
        .map(|(ci, (oc, dc))| {
            let mut s = Scratch::new(c);
            if kernel == Kernel::Lanes {
                let mut ls = super::lanes::Lanes::new(&p);
                super::lanes::vjp_chunk(&p, &mut s, &mut ls, inputs, cot, ci * CHUNK, oc, dc);
            } else {
                for (j, h) in oc.chunks_mut(k).enumerate() {
                    let i = ci * CHUNK + j;
                    let x = row(inputs, ni, i);
                    forward_one(&p, &mut s, x, h);
                    let di = if ni == 0 {
                        &mut [][..]
                    } else {
                        &mut dc[j * ni..(j + 1) * ni]
                    };
                    di.fill(0.0);
                    backward_one(&p, &mut s, x, &cot[i * k..(i + 1) * k], di);
                }
            }
            for (ps, ts) in p.singles.iter().zip(&s.tau_sum) {
                for (r, a) in &ps.rows {
                    let g = r[0] * ts[0] + r[1] * ts[1] + r[2] * ts[2];
                    a.accumulate(g, params, &[], &mut s.dparams, &mut []);
                }
            }
            s.dparams
        })
        .collect();
    for part in partials {
        r.dparams.iter_mut().zip(part).for_each(|(d, v)| *d += v);
    }
    debug_assert_eq!(r.dparams.len(), np);
    Ok(r)
}
