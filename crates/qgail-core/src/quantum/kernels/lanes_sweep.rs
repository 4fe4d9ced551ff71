//! The forward and adjoint sweeps of the lane kernels, stage by stage, on [`W`] samples at
//! once (the last group of a chunk is padded by repeating a sample with a zero cotangent).
//!
//! Beyond the scalar sweep ([`super::scalar`]) they take these shortcuts, all exact:
//! - the first stage of single-qubit blocks acts on |0…0⟩, so its state is the product
//!   ⊗_q U_q|0⟩, built in one pass;
//! - the forward sweep keeps ψ at the start of every stage (a checkpoint), so the adjoint
//!   sweep never undoes ψ: for each stage it reads the τ of all its blocks in the frame
//!   after the stage (they commute, `adjoint.md`) from the checkpoint after it and λ, then
//!   undoes the stage on λ alone (and not at all for the first stage);
//! - blocks are applied, undone and measured two qubits per pass ([`super::lanes_ops`]);
//! - the leading stages without encoded angles are the same for every sample: the forward
//!   sweep starts from their output state (`Prepared::psi_const`), and the adjoint sweep
//!   stops there and adds λ over the lanes, to be swept back once per batch.

use num_complex::Complex64 as C64;

use super::compile::{Diag, Single, Stage};
use super::lanes::{dagger, C, M, V, W};
use super::lanes_block::{block_lanes, prefix_grads_lanes};
use super::lanes_ops::{apply1, apply2, cnot, dense, product_state, scale_signs, tau1, tau2, Tau};
use super::prepared::{diag_phases, PrepDiag, Prepared, Scratch};
use crate::quantum::gates::Angle;

/// Lane-major scratch buffers of one chunk.
pub(in crate::quantum) struct Lanes {
    psi: Vec<C>,
    lam: Vec<C>,
    /// `ckpt[k]`: ψ at the start of stage k (k ≥ 1).
    ckpt: Vec<Vec<C>>,
    /// Per single block: its matrix per lane.
    us: Vec<M>,
    /// Per prefix op: the half-angle (cos, sin) per lane.
    cs: Vec<(V, V)>,
    phis: Vec<(C, C)>,
    /// Buffers of records already swept back, reused by the next records
    /// ([`Lanes::record`]); at most `max_spares` of them.
    spares: Vec<LanesRecord>,
    /// How many spares fit in [`SPARES_MAX_BYTES`].
    max_spares: usize,
}

/// The most memory the spare record buffers of one [`Lanes`] hold (as much as one record
/// of a batch may hold, `record::RECORD_MAX_BYTES`).
const SPARES_MAX_BYTES: usize = 64 << 20;

impl Lanes {
    pub(in crate::quantum) fn new(p: &Prepared) -> Self {
        let c = p.circuit;
        let dim = 1 << c.num_qubits();
        let s = c.schedule();
        Self {
            psi: vec![C::ZERO; dim],
            lam: vec![C::ZERO; dim],
            ckpt: (0..s.stages.len())
                .map(|k| {
                    if k == 0 {
                        Vec::new()
                    } else {
                        vec![C::ZERO; dim]
                    }
                })
                .collect(),
            us: vec![[C::ZERO; 4]; s.n_single],
            cs: vec![(V::ONE, V::ZERO); s.n_prefix],
            phis: vec![(C::ZERO, C::ZERO); c.num_qubits()],
            spares: Vec::new(),
            max_spares: SPARES_MAX_BYTES / Self::record_bytes(c.num_qubits(), s.stages.len()),
        }
    }
}

/// What the adjoint sweep of one group of lanes reads from its forward sweep: ψ, the
/// checkpoints, the block matrices and the half-angles (a recorded forward pass,
/// `batch::Record`).
pub(in crate::quantum) struct LanesRecord {
    psi: Vec<C>,
    ckpt: Vec<Vec<C>>,
    us: Vec<M>,
    cs: Vec<(V, V)>,
}

impl LanesRecord {
    fn empty() -> Self {
        Self {
            psi: Vec::new(),
            ckpt: Vec::new(),
            us: Vec::new(),
            cs: Vec::new(),
        }
    }
}

impl Lanes {
    /// What the adjoint sweep reads, after `forward_lanes` with `keep`. The buffers move
    /// into the record, and this group's buffers are replaced by a spare record's (or
    /// copies): the next forward sweep writes every part of them that an adjoint sweep
    /// reads (ψ from the start, the checkpoints after the constant prefix, the blocks and
    /// half-angles of every stage it applies) before reading it, so what they held does
    /// not matter. Moving instead of copying saves the copy and the fresh pages a copy
    /// faults in.
    pub(in crate::quantum) fn record(&mut self) -> LanesRecord {
        let mut r = self.spares.pop().unwrap_or_else(|| LanesRecord {
            psi: self.psi.clone(),
            ckpt: self.ckpt.clone(),
            us: self.us.clone(),
            cs: self.cs.clone(),
        });
        self.exchange(&mut r);
        r
    }

    /// Put a recorded forward sweep back in place of running it again. The buffers are
    /// exchanged, not copied; the record's new contents (this group's old buffers) are
    /// kept as a spare for a later [`Lanes::record`] while there is room for one.
    pub(in crate::quantum) fn restore(&mut self, r: &mut LanesRecord) {
        self.exchange(r);
        if self.spares.len() < self.max_spares {
            self.spares.push(std::mem::replace(r, LanesRecord::empty()));
        }
    }

    fn exchange(&mut self, r: &mut LanesRecord) {
        std::mem::swap(&mut self.psi, &mut r.psi);
        std::mem::swap(&mut self.ckpt, &mut r.ckpt);
        std::mem::swap(&mut self.us, &mut r.us);
        std::mem::swap(&mut self.cs, &mut r.cs);
    }

    /// Bytes a record of a circuit with `stages` stages on `n` qubits holds.
    pub(in crate::quantum) fn record_bytes(n: usize, stages: usize) -> usize {
        (stages + 1) * (1usize << n) * std::mem::size_of::<C>()
    }
}

#[inline(always)]
fn matrices<const F: bool>(p: &Prepared, ls: &mut Lanes, bs: &[Single], xs: &[&[f64]; W]) {
    for b in bs {
        let cs = &mut ls.cs[b.prefix_slot..b.prefix_slot + b.split];
        block_lanes::<F>(p, b, cs, xs, &mut ls.us[b.slot]);
    }
}

/// Lane `l` of `c` times the phase `ph`.
fn mul_lane(c: &mut C, l: usize, ph: C64) {
    let z = C64::new(c.re.0[l], c.im.0[l]) * ph;
    (c.re.0[l], c.im.0[l]) = (z.re, z.im);
}

/// `v ← D v` lane by lane for a diagonal that depends on the sample (`conj`: by conj D);
/// `mul(v_x, l, phase)` multiplies lane l of one entry.
fn per_sample_diag<T>(
    p: &Prepared,
    s: &mut Scratch,
    v: &mut [T],
    mul: impl Fn(&mut T, usize, C64),
    d: &Diag,
    xs: &[&[f64]; W],
    conj: bool,
) {
    let n = p.circuit.num_qubits();
    for (l, x) in xs.iter().enumerate() {
        diag_phases(n, d, p.params, x, &mut s.tmp);
        for (a, ph) in v.iter_mut().zip(&s.tmp) {
            mul(a, l, if conj { ph.conj() } else { *ph });
        }
    }
}

/// Forward sweep of the lanes; `xs[l]` is lane l's input row. Leaves ψ in `ls`, and with
/// `keep` the checkpoints the adjoint sweep reads.
#[inline(always)]
pub(in crate::quantum) fn forward_lanes<const F: bool>(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    xs: &[&[f64]; W],
    h: &mut [V],
    keep: bool,
) {
    let c = p.circuit;
    let stages = &c.schedule().stages;
    let k0 = c.schedule().const_prefix;
    if k0 > 0 {
        for (a, v) in ls.psi.iter_mut().zip(p.psi_const.iter()) {
            *a = C::splat(v.re, v.im);
        }
    } else if let Some(Stage::Singles(bs)) = stages.first() {
        matrices::<F>(p, ls, bs, xs);
        ls.phis.fill((C::splat(1.0, 0.0), C::ZERO));
        for b in bs {
            let u = &ls.us[b.slot];
            ls.phis[b.q] = (u[0], u[2]);
        }
        product_state::<F>(&mut ls.psi, &ls.phis);
    } else {
        ls.psi.fill(C::ZERO);
        ls.psi[0] = C::splat(1.0, 0.0);
    }
    for (si, st) in stages.iter().enumerate().skip(k0) {
        if keep && si > k0 {
            ls.ckpt[si].copy_from_slice(&ls.psi);
        }
        match st {
            Stage::Singles(_) if si == 0 => {}
            Stage::Singles(bs) => {
                matrices::<F>(p, ls, bs, xs);
                for pair in bs.chunks(2) {
                    match pair {
                        [a, b] => {
                            apply2::<F>(&mut ls.psi, (a.q, &ls.us[a.slot]), (b.q, &ls.us[b.slot]))
                        }
                        [a] => apply1::<F>(&mut ls.psi, a.q, &ls.us[a.slot]),
                        _ => unreachable!(),
                    }
                }
            }
            Stage::Diag(d) => match &p.diags[si] {
                PrepDiag::Signs(d) => scale_signs(&mut ls.psi, d),
                PrepDiag::Phases(d) => {
                    for (a, ph) in ls.psi.iter_mut().zip(d) {
                        *a = a.cmul::<F>(C::splat(ph.re, ph.im));
                    }
                }
                _ => per_sample_diag(p, s, &mut ls.psi, mul_lane, d, xs, false),
            },
            Stage::Cnot(ctl, t) => cnot(&mut ls.psi, *ctl, *t),
            Stage::Dense(d) => dense::<F>(&mut ls.psi, d.a, d.b, &d.m),
        }
    }
    match &c.obs_diag {
        Some(d) => {
            h.fill(V::ZERO);
            for (x, a) in ls.psi.iter().enumerate() {
                let pr = a.norm_sqr::<F>();
                for (hk, dk) in h.iter_mut().zip(d) {
                    *hk = pr.fma::<F>(V::splat(dk[x]), *hk);
                }
            }
        }
        None => {
            for l in 0..W {
                lane_to_scalar(&ls.psi, l, &mut s.psi);
                for (hk, o) in h.iter_mut().zip(c.observables()) {
                    hk.0[l] = o.expectation(&s.psi);
                }
            }
        }
    }
}

fn lane_to_scalar(v: &[C], l: usize, out: &mut [C64]) {
    for (a, o) in v.iter().zip(out.iter_mut()) {
        *o = C64::new(a.re.0[l], a.im.0[l]);
    }
}

/// Adjoint sweep of the lanes after `forward_lanes`; `cot[k]` lane-wise ∂L/∂h_k,
/// `dx[l]` lane l's input gradient; parameter gradients accumulate in `s`.
#[inline(always)]
pub(in crate::quantum) fn backward_lanes<const F: bool>(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    xs: &[&[f64]; W],
    cot: &[V],
    dx: &mut [&mut [f64]],
) {
    let c = p.circuit;
    init_lambda::<F>(p, s, ls, cot);
    let stages = &c.schedule().stages;
    let k0 = c.schedule().const_prefix;
    let Lanes {
        psi,
        lam,
        ckpt,
        us,
        cs,
        ..
    } = ls;
    for (si, st) in stages.iter().enumerate().skip(k0).rev() {
        let after: &[C] = if si + 1 < stages.len() {
            &ckpt[si + 1]
        } else {
            &psi[..]
        };
        match st {
            Stage::Singles(bs) => {
                for pair in bs.chunks(2) {
                    match pair {
                        [a, b] => {
                            let (ta, tb) = tau2::<F>(after, lam, a.q, b.q);
                            block_grads(p, s, a, cs, &ta, xs, dx);
                            block_grads(p, s, b, cs, &tb, xs, dx);
                        }
                        [a] => {
                            let t = tau1::<F>(after, lam, a.q);
                            block_grads(p, s, a, cs, &t, xs, dx);
                        }
                        _ => unreachable!(),
                    }
                }
                if si == 0 {
                    continue;
                }
                for pair in bs.chunks(2) {
                    match pair {
                        [a, b] => {
                            let (ua, ub) = (dagger(&us[a.slot]), dagger(&us[b.slot]));
                            apply2::<F>(lam, (a.q, &ua), (b.q, &ub));
                        }
                        [a] => apply1::<F>(lam, a.q, &dagger(&us[a.slot])),
                        _ => unreachable!(),
                    }
                }
            }
            Stage::Diag(d) => {
                zz_grads::<F>(p, s, d, after, lam, xs, dx);
                match &p.diags[si] {
                    PrepDiag::Signs(d) => scale_signs(lam, d),
                    PrepDiag::Phases(d) => {
                        for (a, ph) in lam.iter_mut().zip(d) {
                            *a = a.cmul::<F>(C::splat(ph.re, -ph.im));
                        }
                    }
                    _ => per_sample_diag(p, s, lam, mul_lane, d, xs, true),
                }
            }
            Stage::Cnot(ctl, t) => cnot(lam, *ctl, *t),
            Stage::Dense(d) => dense::<F>(lam, d.a, d.b, &d.md),
        }
    }
    if k0 > 0 {
        // The batch-constant stages are swept once per batch (`scalar::const_prefix_grads`).
        for (acc, v) in s.lam_sum.iter_mut().zip(lam.iter()) {
            *acc += C64::new(v.re.sum(), v.im.sum());
        }
    }
}

/// Derivatives of the sample-dependent or trainable RZZ angles of a diagonal stage:
/// Im⟨λ|Z_aZ_b|ψ⟩ in the frame after the stage (every Z_aZ_b commutes with it).
#[inline(always)]
fn zz_grads<const F: bool>(
    p: &Prepared,
    s: &mut Scratch,
    d: &Diag,
    psi: &[C],
    lam: &[C],
    xs: &[&[f64]; W],
    dx: &mut [&mut [f64]],
) {
    for &(qa, qb, angle) in &d.zz {
        if matches!(angle, Angle::Const(_)) {
            continue;
        }
        let mut g = V::ZERO;
        for (x, (a, l)) in psi.iter().zip(lam).enumerate() {
            let im = l.conj_mul_im::<F>(*a);
            g = if ((x >> qa) ^ (x >> qb)) & 1 == 0 {
                g.plus(im)
            } else {
                g.minus(im)
            };
        }
        for l in 0..W {
            angle.accumulate(g.0[l], p.params, xs[l], &mut s.dparams, dx[l]);
        }
    }
}

/// Gradients of one block from its τ (frame after the block): the batch-constant suffix
/// only needs Σ_lanes τ, the per-sample prefix ops get theirs lane by lane.
#[inline(always)]
fn block_grads(
    p: &Prepared,
    s: &mut Scratch,
    b: &Single,
    cs: &[(V, V)],
    tau: &Tau,
    xs: &[&[f64]; W],
    dx: &mut [&mut [f64]],
) {
    let ts = &mut s.tau_sum[b.slot];
    for i in 0..3 {
        ts[i] += tau[i].sum();
    }
    if b.split > 0 {
        let cs = &cs[b.prefix_slot..b.prefix_slot + b.split];
        prefix_grads_lanes(p, b, cs, tau, xs, &mut s.dparams, dx);
    }
}

/// λ = O_c ψ into `ls.lam`, O_c = Σ_k cot_k O_k.
#[inline(always)]
fn init_lambda<const F: bool>(p: &Prepared, s: &mut Scratch, ls: &mut Lanes, cot: &[V]) {
    let c = p.circuit;
    match &c.obs_diag {
        Some(d) => {
            for (x, (a, dst)) in ls.psi.iter().zip(ls.lam.iter_mut()).enumerate() {
                let mut w = V::ZERO;
                for (ck, dk) in cot.iter().zip(d) {
                    w = ck.fma::<F>(V::splat(dk[x]), w);
                }
                *dst = a.scale(w);
            }
        }
        None => {
            for l in 0..W {
                lane_to_scalar(&ls.psi, l, &mut s.psi);
                s.lam.fill(C64::new(0.0, 0.0));
                for (ck, o) in cot.iter().zip(c.observables()) {
                    for (coef, ps) in &o.terms {
                        ps.apply_add(ck.0[l] * coef, &s.psi, &mut s.lam);
                    }
                }
                for (dst, v) in ls.lam.iter_mut().zip(&s.lam) {
                    (dst.re.0[l], dst.im.0[l]) = (v.re, v.im);
                }
            }
        }
    }
}
