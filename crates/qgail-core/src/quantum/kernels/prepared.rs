//! Per-batch precomputation shared by the scalar, product and lane kernels: the constant
//! suffix matrix of every fused single-qubit block, the τ maps across it (`adjoint.md`),
//! the constant diagonals of CZ/RZZ stages, per-chunk scratch buffers, and the per-sample
//! block matrix and encoding-gate gradients of the scalar kernels.

use std::sync::Arc;

use num_complex::Complex64 as C64;

use super::compile::{Diag, Op1, Single, Stage};
use super::prepared_cache;
use crate::quantum::circuit::Circuit;
use crate::quantum::gates::{
    apply_1q, frame_rot, hadamard, mul, pauli_x, rot, Angle, Axis, I2, M2,
};
use crate::quantum::unitary::apply_2q;

type Cols = [[f64; 3]; 3];

pub(in crate::quantum) struct PrepSingle {
    pub(in crate::quantum) suffix: M2,
    /// τ before the suffix = Σ_j cols[j] · τ_after[j].
    pub(in crate::quantum) cols: Cols,
    /// For each suffix rotation: (row r, angle) with ∂f/∂θ = r · τ_after.
    pub(in crate::quantum) rows: Vec<([f64; 3], Angle)>,
}

pub(in crate::quantum) enum PrepDiag {
    Signs(Vec<f64>),
    Phases(Vec<C64>),
    PerSample,
    None,
}

/// Per-batch precomputation for one parameter vector.
pub struct Prepared<'a> {
    pub(in crate::quantum) circuit: &'a Circuit,
    pub(in crate::quantum) params: &'a [f64],
    pub(in crate::quantum) singles: Arc<Vec<PrepSingle>>,
    pub(in crate::quantum) diags: Arc<Vec<PrepDiag>>,
    /// The state after the batch-constant leading stages (`Schedule::const_prefix`).
    pub(in crate::quantum) psi_const: Arc<Vec<C64>>,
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

/// `m ← G·m` for the op's matrix G, without a full 2×2 product.
#[inline(always)]
fn lmul_op(op: &Op1, (c, s): (f64, f64), m: &mut M2) {
    let (r0, r1) = ([m[0], m[1]], [m[2], m[3]]);
    match op {
        Op1::Rot(Axis::Z, _) => {
            let (e0, e1) = (C64::new(c, -s), C64::new(c, s));
            *m = [r0[0] * e0, r0[1] * e0, r1[0] * e1, r1[1] * e1];
        }
        Op1::Rot(Axis::Y, _) => {
            *m = [
                r0[0] * c - r1[0] * s,
                r0[1] * c - r1[1] * s,
                r0[0] * s + r1[0] * c,
                r0[1] * s + r1[1] * c,
            ];
        }
        Op1::Rot(Axis::X, _) => {
            let is = C64::new(0.0, -s); // −i s
            *m = [
                r0[0] * c + r1[0] * is,
                r0[1] * c + r1[1] * is,
                r0[0] * is + r1[0] * c,
                r0[1] * is + r1[1] * c,
            ];
        }
        _ => *m = mul(&op_matrix(op, (c, s)), m),
    }
}

fn half_cs(theta: f64) -> (f64, f64) {
    let (s, c) = super::trig::sin_cos(0.5 * theta);
    (c, s)
}

/// The phases of a diagonal stage for one sample.
pub(in crate::quantum) fn diag_phases(
    n: usize,
    d: &Diag,
    params: &[f64],
    inputs: &[f64],
    out: &mut [C64],
) {
    for (x, o) in out.iter_mut().enumerate().take(1 << n) {
        *o = C64::new(1.0, 0.0);
        for &(a, b) in &d.cz {
            if (x >> a) & 1 == 1 && (x >> b) & 1 == 1 {
                *o = -*o;
            }
        }
    }
    for &(a, b, angle) in &d.zz {
        let (c, s) = half_cs(angle.value(params, inputs));
        let (same, diff) = (C64::new(c, -s), C64::new(c, s));
        for (x, o) in out.iter_mut().enumerate().take(1 << n) {
            *o *= if ((x >> a) ^ (x >> b)) & 1 == 0 {
                same
            } else {
                diff
            };
        }
    }
}

impl PrepSingle {
    fn new(b: &Single, params: &[f64]) -> Self {
        let mut suffix = I2;
        for op in &b.ops[b.split..] {
            suffix = mul(&op_matrix(op, const_cs(op, params)), &suffix);
        }
        let mut cols: Cols = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let mut rows = Vec::new();
        for op in b.ops[b.split..].iter().rev() {
            if let Op1::Rot(axis, a) = op {
                let ax = *axis as usize;
                rows.push(([cols[0][ax], cols[1][ax], cols[2][ax]], *a));
            }
            for c in cols.iter_mut() {
                frame_op(c, op, const_cs(op, params));
            }
        }
        Self { suffix, cols, rows }
    }
}

fn const_cs(op: &Op1, params: &[f64]) -> (f64, f64) {
    match op {
        Op1::Rot(_, a) => half_cs(a.value(params, &[])),
        _ => (1.0, 0.0),
    }
}

impl<'a> Prepared<'a> {
    /// Precompute the batch-constant parts, or take them from this thread's last calls on
    /// the same circuit with the same parameters (`prepared_cache`: the same values, so the
    /// same bits). `params` must have been checked.
    pub fn new(circuit: &'a Circuit, params: &'a [f64]) -> Self {
        match prepared_cache::get(circuit, params) {
            Some(p) => p,
            None => {
                let p = Self::compute(circuit, params);
                prepared_cache::put(&p);
                p
            }
        }
    }

    /// [`Prepared::new`] without the cache.
    pub(in crate::quantum) fn compute(circuit: &'a Circuit, params: &'a [f64]) -> Self {
        let n = circuit.num_qubits();
        let sched = circuit.schedule();
        let singles = sched
            .singles()
            .map(|b| PrepSingle::new(b, params))
            .collect();
        let diags = sched
            .stages
            .iter()
            .map(|st| match st {
                Stage::Diag(d) if !d.constant => PrepDiag::PerSample,
                Stage::Diag(d) => {
                    let mut v = vec![C64::new(0.0, 0.0); 1 << n];
                    diag_phases(n, d, params, &[], &mut v);
                    if d.zz.is_empty() {
                        PrepDiag::Signs(v.iter().map(|v| v.re).collect())
                    } else {
                        PrepDiag::Phases(v)
                    }
                }
                _ => PrepDiag::None,
            })
            .collect();
        let mut p = Self {
            circuit,
            params,
            singles: Arc::new(singles),
            diags: Arc::new(diags),
            psi_const: Arc::default(),
        };
        p.psi_const = Arc::new(p.const_state());
        p
    }

    /// ψ after the batch-constant leading stages, once per batch.
    fn const_state(&self) -> Vec<C64> {
        let sched = self.circuit.schedule();
        let mut psi = vec![C64::new(0.0, 0.0); 1 << self.circuit.num_qubits()];
        psi[0] = C64::new(1.0, 0.0);
        for (si, st) in sched.stages[..sched.const_prefix].iter().enumerate() {
            match (st, &self.diags[si]) {
                (Stage::Singles(bs), _) => {
                    for b in bs {
                        apply_1q(&mut psi, b.q, &self.singles[b.slot].suffix);
                    }
                }
                (Stage::Diag(_), PrepDiag::Signs(d)) => {
                    psi.iter_mut().zip(d).for_each(|(v, d)| *v *= *d)
                }
                (Stage::Diag(_), PrepDiag::Phases(d)) => {
                    psi.iter_mut().zip(d).for_each(|(v, d)| *v *= *d)
                }
                (Stage::Cnot(ctl, t), _) => {
                    for x in 0..psi.len() {
                        if (x >> ctl) & 1 == 1 && (x >> t) & 1 == 0 {
                            psi.swap(x, x | (1 << t));
                        }
                    }
                }
                (Stage::Dense(d), _) => apply_2q(&mut psi, d.a, d.b, &d.m),
                _ => unreachable!("a constant diagonal has prepared phases"),
            }
        }
        psi
    }

    /// Add the gradients of every block's batch-constant suffix from Σ_samples τ
    /// (`s.tau_sum`, frame after the block) into `s.dparams`.
    pub(in crate::quantum) fn suffix_grads(&self, s: &mut Scratch) {
        for (ps, ts) in self.singles.iter().zip(&s.tau_sum) {
            for (r, a) in &ps.rows {
                let g = r[0] * ts[0] + r[1] * ts[1] + r[2] * ts[2];
                a.accumulate(g, self.params, &[], &mut s.dparams, &mut []);
            }
        }
    }
}

/// Per-chunk scratch buffers (no allocation per sample).
pub(in crate::quantum) struct Scratch {
    pub(in crate::quantum) psi: Vec<C64>,
    pub(in crate::quantum) lam: Vec<C64>,
    pub(in crate::quantum) us: Vec<M2>,
    pub(in crate::quantum) cs: Vec<(f64, f64)>,
    pub(in crate::quantum) tmp: Vec<C64>,
    pub(in crate::quantum) tau_sum: Vec<[f64; 3]>,
    pub(in crate::quantum) dparams: Vec<f64>,
    pub(in crate::quantum) wdiag: Vec<f64>,
    /// Per qubit: the Bloch vector of the product kernel.
    pub(in crate::quantum) bloch: Vec<[f64; 3]>,
    /// Σ_samples λ in the frame after the batch-constant stages (lane kernel).
    pub(in crate::quantum) lam_sum: Vec<C64>,
}

impl Scratch {
    /// Zero the per-chunk gradient accumulators (the buffers are reused across chunks).
    pub(in crate::quantum) fn reset(&mut self) {
        self.tau_sum.fill([0.0; 3]);
        self.dparams.fill(0.0);
        self.lam_sum.fill(C64::new(0.0, 0.0));
    }

    pub(in crate::quantum) fn new(c: &Circuit) -> Self {
        let dim = 1 << c.num_qubits();
        let z = C64::new(0.0, 0.0);
        Self {
            psi: vec![z; dim],
            lam: vec![z; dim],
            us: vec![I2; c.schedule().n_single],
            cs: vec![(1.0, 0.0); c.schedule().n_prefix],
            tmp: vec![z; dim],
            tau_sum: vec![[0.0; 3]; c.schedule().n_single],
            dparams: vec![0.0; c.num_params()],
            wdiag: vec![0.0; dim],
            bloch: vec![[0.0; 3]; c.num_qubits()],
            lam_sum: vec![z; dim],
        }
    }
}

/// The fused matrix of a single-qubit block for one sample; stores the prefix
/// half-angle (cos, sin) pairs in `cs`.
#[inline]
pub(in crate::quantum) fn block_matrix(
    p: &Prepared,
    b: &Single,
    inputs: &[f64],
    cs: &mut [(f64, f64)],
) -> M2 {
    if b.split == 0 {
        return p.singles[b.slot].suffix;
    }
    for (k, op) in b.ops[..b.split].iter().enumerate() {
        cs[k] = match op {
            Op1::Rot(_, a) => half_cs(a.value(p.params, inputs)),
            _ => (1.0, 0.0),
        };
    }
    block_matrix_from_cs(p, b, cs)
}

/// [`block_matrix`] from its prefix half-angle (cos, sin) pairs, already in `cs`.
#[inline]
pub(in crate::quantum) fn block_matrix_from_cs(p: &Prepared, b: &Single, cs: &[(f64, f64)]) -> M2 {
    let ps = &p.singles[b.slot];
    if b.split == 0 {
        return ps.suffix;
    }
    let mut m = I2;
    for (op, &v) in b.ops[..b.split].iter().zip(cs) {
        lmul_op(op, v, &mut m);
    }
    mul(&ps.suffix, &m)
}

/// The prefix half-angle (cos, sin) pairs of every block of `blocks` for one sample into
/// `cs` (indexed by prefix slot): [`block_matrix`]'s pairs, the same bits, with the sines
/// and cosines taken eight at a time (`trig::sin_cos8`, the same kernel per lane).
pub(in crate::quantum) fn prefix_half_angles(
    p: &Prepared,
    blocks: &[Single],
    inputs: &[f64],
    cs: &mut [(f64, f64)],
) {
    const L: usize = 8;
    let (mut half, mut slot, mut n) = ([0.0; L], [0usize; L], 0);
    let flush = |half: &mut [f64; L], slot: &[usize; L], n: usize, cs: &mut [(f64, f64)]| {
        half[n..].fill(0.0);
        let (sn, cn) = super::trig::sin_cos8(half);
        for i in 0..n {
            cs[slot[i]] = (cn[i], sn[i]);
        }
    };
    for b in blocks {
        for (k, op) in b.ops[..b.split].iter().enumerate() {
            match op {
                Op1::Rot(_, a) => {
                    half[n] = 0.5 * a.value(p.params, inputs);
                    slot[n] = b.prefix_slot + k;
                    n += 1;
                    if n == L {
                        flush(&mut half, &slot, n, cs);
                        n = 0;
                    }
                }
                _ => cs[b.prefix_slot + k] = (1.0, 0.0),
            }
        }
    }
    if n > 0 {
        flush(&mut half, &slot, n, cs);
    }
}

/// Gradients of a block's per-sample prefix ops from τ in the frame after the block.
#[inline]
pub(in crate::quantum) fn prefix_grads(
    p: &Prepared,
    b: &Single,
    cs: &[(f64, f64)],
    tau: [f64; 3],
    inputs: &[f64],
    dparams: &mut [f64],
    dinputs: &mut [f64],
) {
    let (ops, split) = (&b.ops, b.split);
    let cols = &p.singles[b.slot].cols;
    let mut t = [0.0; 3];
    for (j, col) in cols.iter().enumerate() {
        for i in 0..3 {
            t[i] += col[i] * tau[j];
        }
    }
    for k in (0..split).rev() {
        let op = &ops[k];
        if let Op1::Rot(axis, a) = op {
            a.accumulate(t[*axis as usize], p.params, inputs, dparams, dinputs);
        }
        if k > 0 {
            frame_op(&mut t, op, cs[k]);
        }
    }
}
