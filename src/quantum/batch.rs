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

use super::circuit::{Block, Circuit, Op1};
use super::gates::{dagger, frame_rot, hadamard, mul, pauli_x, rot, Angle, I2, M2};
use super::QuantumError;

/// Samples per rayon task.
pub const CHUNK: usize = 32;

type Cols = [[f64; 3]; 3];

struct PrepSingle {
    suffix: M2,
    /// τ before the suffix = Σ_j cols[j] · τ_after[j].
    cols: Cols,
    /// For each suffix rotation: (row r, angle) with ∂f/∂θ = r · τ_after.
    rows: Vec<([f64; 3], Angle)>,
}

enum PrepDiag {
    Signs(Vec<f64>),
    Phases(Vec<C64>),
    PerSample,
    None,
}

/// Per-batch precomputation for one parameter vector.
pub struct Prepared<'a> {
    circuit: &'a Circuit,
    params: &'a [f64],
    singles: Vec<PrepSingle>,
    diags: Vec<PrepDiag>,
}

fn frame_op(t: &mut [f64; 3], op: &Op1, cs: (f64, f64)) {
    match op {
        Op1::Rot(axis, _) => {
            let (c, s) = cs;
            frame_rot(t, *axis, c * c - s * s, 2.0 * c * s)
        }
        Op1::H => *t = [t[2], -t[1], t[0]],
        Op1::X => *t = [t[0], -t[1], -t[2]],
    }
}

fn op_matrix(op: &Op1, cs: (f64, f64)) -> M2 {
    match op {
        Op1::Rot(axis, _) => rot(*axis, cs.0, cs.1),
        Op1::H => hadamard(),
        Op1::X => pauli_x(),
    }
}

fn half_cs(theta: f64) -> (f64, f64) {
    let (s, c) = (0.5 * theta).sin_cos();
    (c, s)
}

fn diag_phases(n: usize, cz: &[(usize, usize)], zz: &[(usize, usize, Angle)], params: &[f64], inputs: &[f64], out: &mut [C64]) {
    for (x, o) in out.iter_mut().enumerate().take(1 << n) {
        *o = C64::new(1.0, 0.0);
        for &(a, b) in cz {
            if (x >> a) & 1 == 1 && (x >> b) & 1 == 1 {
                *o = -*o;
            }
        }
    }
    for &(a, b, angle) in zz {
        let (c, s) = half_cs(angle.value(params, inputs));
        let (same, diff) = (C64::new(c, -s), C64::new(c, s));
        for (x, o) in out.iter_mut().enumerate().take(1 << n) {
            *o *= if ((x >> a) ^ (x >> b)) & 1 == 0 { same } else { diff };
        }
    }
}

impl<'a> Prepared<'a> {
    /// Precompute the batch-constant parts. `params` must have been checked.
    pub fn new(circuit: &'a Circuit, params: &'a [f64]) -> Self {
        let n = circuit.num_qubits();
        let mut singles = Vec::with_capacity(circuit.n_single);
        let mut diags = Vec::with_capacity(circuit.blocks.len());
        for b in &circuit.blocks {
            match b {
                Block::Single { ops, split, .. } => {
                    let mut suffix = I2;
                    for op in &ops[*split..] {
                        let cs = match op {
                            Op1::Rot(_, a) => half_cs(a.value(params, &[])),
                            _ => (1.0, 0.0),
                        };
                        suffix = mul(&op_matrix(op, cs), &suffix);
                    }
                    let mut cols: Cols = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
                    let mut rows = Vec::new();
                    for op in ops[*split..].iter().rev() {
                        let cs = match op {
                            Op1::Rot(axis, a) => {
                                let ax = *axis as usize;
                                rows.push(([cols[0][ax], cols[1][ax], cols[2][ax]], *a));
                                half_cs(a.value(params, &[]))
                            }
                            _ => (1.0, 0.0),
                        };
                        for c in cols.iter_mut() {
                            frame_op(c, op, cs);
                        }
                    }
                    singles.push(PrepSingle { suffix, cols, rows });
                    diags.push(PrepDiag::None);
                }
                Block::Diag { cz, zz, constant } => {
                    diags.push(if !*constant {
                        PrepDiag::PerSample
                    } else {
                        let mut d = vec![C64::new(0.0, 0.0); 1 << n];
                        diag_phases(n, cz, zz, params, &[], &mut d);
                        if zz.is_empty() {
                            PrepDiag::Signs(d.iter().map(|v| v.re).collect())
                        } else {
                            PrepDiag::Phases(d)
                        }
                    })
                }
                Block::Cnot(..) => diags.push(PrepDiag::None),
            }
        }
        Self { circuit, params, singles, diags }
    }
}

/// Per-chunk scratch buffers (no allocation per sample).
struct Scratch {
    psi: Vec<C64>,
    lam: Vec<C64>,
    us: Vec<M2>,
    cs: Vec<(f64, f64)>,
    tmp: Vec<C64>,
    tau_sum: Vec<[f64; 3]>,
    dparams: Vec<f64>,
    wdiag: Vec<f64>,
}

impl Scratch {
    fn new(c: &Circuit) -> Self {
        let dim = 1 << c.num_qubits();
        let z = C64::new(0.0, 0.0);
        Self {
            psi: vec![z; dim],
            lam: vec![z; dim],
            us: vec![I2; c.n_single],
            cs: vec![(1.0, 0.0); c.n_prefix],
            tmp: vec![z; dim],
            tau_sum: vec![[0.0; 3]; c.n_single],
            dparams: vec![0.0; c.num_params()],
            wdiag: vec![0.0; dim],
        }
    }
}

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
            Block::Single { q, ops, split, slot, prefix_slot } => {
                let ps = &p.singles[*slot];
                let u = if *split == 0 {
                    ps.suffix
                } else {
                    let mut m = I2;
                    for (k, op) in ops[..*split].iter().enumerate() {
                        let cs = match op {
                            Op1::Rot(_, a) => half_cs(a.value(p.params, inputs)),
                            _ => (1.0, 0.0),
                        };
                        s.cs[prefix_slot + k] = cs;
                        m = mul(&op_matrix(op, cs), &m);
                    }
                    mul(&ps.suffix, &m)
                };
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

fn cnot(psi: &mut [C64], ctl: usize, t: usize) {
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
            Block::Single { q, ops, split, slot, prefix_slot } => {
                let ud = dagger(&s.us[*slot]);
                let tau = single_back(&mut s.psi, &mut s.lam, *q, &ud);
                let ts = &mut s.tau_sum[*slot];
                ts[0] += tau[0];
                ts[1] += tau[1];
                ts[2] += tau[2];
                if *split > 0 {
                    let cols = &p.singles[*slot].cols;
                    let mut t = [0.0; 3];
                    for (j, col) in cols.iter().enumerate() {
                        for i in 0..3 {
                            t[i] += col[i] * tau[j];
                        }
                    }
                    for k in (0..*split).rev() {
                        let op = &ops[k];
                        let cs = s.cs[prefix_slot + k];
                        if let Op1::Rot(axis, a) = op {
                            a.accumulate(t[*axis as usize], p.params, inputs, &mut s.dparams, dinputs);
                        }
                        if k > 0 {
                            frame_op(&mut t, op, cs);
                        }
                    }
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
                        s.psi.iter_mut().zip(&s.tmp).for_each(|(v, d)| *v *= d.conj());
                        s.lam.iter_mut().zip(&s.tmp).for_each(|(v, d)| *v *= d.conj());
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
        return Err(QuantumError::InputShape { n_inputs: c.num_inputs(), len: inputs.len() });
    }
    Ok(())
}

fn row<'x>(inputs: &'x [f64], ni: usize, i: usize) -> &'x [f64] {
    &inputs[i * ni..(i + 1) * ni]
}

/// **h** for a batch: `inputs` is `[batch, n_inputs]`, `out` is `[batch, K]` (row-major).
pub fn forward(c: &Circuit, params: &[f64], inputs: &[f64], batch: usize, out: &mut [f64]) -> Result<(), QuantumError> {
    check(c, params, inputs, batch)?;
    let (ni, k) = (c.num_inputs(), c.num_outputs());
    assert_eq!(out.len(), batch * k, "output buffer");
    let p = Prepared::new(c, params);
    out.par_chunks_mut(CHUNK * k).enumerate().for_each(|(ci, oc)| {
        let mut s = Scratch::new(c);
        for (j, h) in oc.chunks_mut(k).enumerate() {
            forward_one(&p, &mut s, row(inputs, ni, ci * CHUNK + j), h);
        }
    });
    Ok(())
}

/// Forward and adjoint VJP. `cot` is `[batch, K]` (∂L/∂h); returns **h** in `out`,
/// ∂L/∂params (summed over the batch) in `dparams` and ∂L/∂inputs in `dinputs`.
pub fn vjp(
    c: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
    cot: &[f64],
    out: &mut [f64],
    dparams: &mut [f64],
    dinputs: &mut [f64],
) -> Result<(), QuantumError> {
    check(c, params, inputs, batch)?;
    let (ni, k, np) = (c.num_inputs(), c.num_outputs(), c.num_params());
    assert!(out.len() == batch * k && cot.len() == batch * k && dparams.len() == np && dinputs.len() == inputs.len());
    if let Some(i) = cot.iter().position(|v| !v.is_finite()) {
        return Err(QuantumError::NonFinite { what: format!("cotangent {i}") });
    }
    let p = Prepared::new(c, params);
    let mut din_chunks: Vec<&mut [f64]> =
        if ni == 0 { (0..batch.div_ceil(CHUNK)).map(|_| &mut [][..]).collect() } else { dinputs.chunks_mut(CHUNK * ni).collect() };
    din_chunks.truncate(batch.div_ceil(CHUNK));
    let partials: Vec<Vec<f64>> = out
        .par_chunks_mut(CHUNK * k)
        .zip(din_chunks.into_par_iter())
        .enumerate()
        .map(|(ci, (oc, dc))| {
            let mut s = Scratch::new(c);
            for (j, h) in oc.chunks_mut(k).enumerate() {
                let i = ci * CHUNK + j;
                let x = row(inputs, ni, i);
                forward_one(&p, &mut s, x, h);
                let di = if ni == 0 { &mut [][..] } else { &mut dc[j * ni..(j + 1) * ni] };
                di.fill(0.0);
                backward_one(&p, &mut s, x, &cot[i * k..(i + 1) * k], di);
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
    dparams.fill(0.0);
    for part in partials {
        dparams.iter_mut().zip(part).for_each(|(d, v)| *d += v);
    }
    Ok(())
}
