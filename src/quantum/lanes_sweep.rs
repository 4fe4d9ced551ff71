//! The forward and adjoint sweeps of the lane kernels, stage by stage, on [`W`] samples at
//! once (the last group of a chunk is padded by repeating a sample with a zero cotangent).
//!
//! Beyond the scalar sweep ([`super::scalar`]) they take two shortcuts, both exact:
//! - the first stage of single-qubit blocks acts on |0…0⟩, so its state is the product
//!   ⊗_q U_q|0⟩, built in one pass; in the adjoint sweep its τ are read in the frame after
//!   the stage (the blocks commute) and nothing is undone, since ψ_0 is never needed;
//! - blocks are applied and undone two qubits per pass ([`super::lanes_ops`]).

use num_complex::Complex64 as C64;

use super::compile::{Diag, Single, Stage};
use super::gates::Angle;
use super::lanes::{dagger, C, M, V, W};
use super::lanes_block::{block_lanes, prefix_grads_lanes};
use super::lanes_ops::{apply1, apply2, back1, back2, cnot, product_state, scale_signs, scale_signs_pl, Tau, PL};
use super::prepared::{diag_phases, PrepDiag, Prepared, Scratch};

/// Lane-major scratch buffers of one chunk.
pub(super) struct Lanes {
    psi: Vec<C>,
    pl: Vec<PL>,
    /// Per single block: its matrix per lane.
    us: Vec<M>,
    /// Per prefix op: the half-angle (cos, sin) per lane.
    cs: Vec<(V, V)>,
    phis: Vec<(C, C)>,
}

impl Lanes {
    pub(super) fn new(p: &Prepared) -> Self {
        let c = p.circuit;
        let dim = 1 << c.num_qubits();
        let s = c.schedule();
        Self {
            psi: vec![C::ZERO; dim],
            pl: vec![PL { p: C::ZERO, l: C::ZERO }; dim],
            us: vec![[C::ZERO; 4]; s.n_single],
            cs: vec![(V::ONE, V::ZERO); s.n_prefix],
            phis: vec![(C::ZERO, C::ZERO); c.num_qubits()],
        }
    }
}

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

/// Forward sweep of the lanes; `xs[l]` is lane l's input row. Leaves ψ in `ls`.
#[inline(always)]
pub(super) fn forward_lanes<const F: bool>(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    xs: &[&[f64]; W],
    h: &mut [V],
) {
    let c = p.circuit;
    let stages = &c.schedule().stages;
    if let Some(Stage::Singles(bs)) = stages.first() {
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
    for (si, st) in stages.iter().enumerate() {
        match st {
            Stage::Singles(_) if si == 0 => {}
            Stage::Singles(bs) => {
                matrices::<F>(p, ls, bs, xs);
                for pair in bs.chunks(2) {
                    match pair {
                        [a, b] => apply2::<F>(&mut ls.psi, (a.q, &ls.us[a.slot]), (b.q, &ls.us[b.slot])),
                        [a] => apply1::<F>(&mut ls.psi, a.q, &ls.us[a.slot]),
                        _ => unreachable!(),
                    }
                }
            }
            Stage::Diag(d) => match &p.diags[si] {
                PrepDiag::Signs(d) => scale_signs(&mut ls.psi, d),
                PrepDiag::Phases(d) => {
                    for (a, ph) in ls.psi.iter_mut().zip(d) {
                        *a = a.mul::<F>(C::splat(ph.re, ph.im));
                    }
                }
                _ => per_sample_diag(p, s, &mut ls.psi, mul_lane, d, xs, false),
            },
            Stage::Cnot(ctl, t) => cnot(&mut ls.psi, *ctl, *t),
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
pub(super) fn backward_lanes<const F: bool>(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    xs: &[&[f64]; W],
    cot: &[V],
    dx: &mut [&mut [f64]],
) {
    let c = p.circuit;
    init_lambda::<F>(p, s, ls, cot);
    for (si, st) in c.schedule().stages.iter().enumerate().rev() {
        match st {
            Stage::Singles(bs) => {
                let undo = si > 0;
                for pair in bs.chunks(2).rev() {
                    match pair {
                        [a, b] => {
                            let (ua, ub) = (dagger(&ls.us[a.slot]), dagger(&ls.us[b.slot]));
                            let ud = undo.then_some((&ua, &ub));
                            let (ta, tb) = back2::<F>(&mut ls.pl, a.q, b.q, ud);
                            block_grads(p, s, a, &ls.cs, &ta, xs, dx);
                            block_grads(p, s, b, &ls.cs, &tb, xs, dx);
                        }
                        [a] => {
                            let ua = dagger(&ls.us[a.slot]);
                            let t = back1::<F>(&mut ls.pl, a.q, undo.then_some(&ua));
                            block_grads(p, s, a, &ls.cs, &t, xs, dx);
                        }
                        _ => unreachable!(),
                    }
                }
            }
            Stage::Diag(d) => {
                let zz: Vec<(usize, usize, Angle)> = d.zz.iter().copied().filter(|z| !matches!(z.2, Angle::Const(_))).collect();
                if !zz.is_empty() {
                    let mut g = vec![V::ZERO; zz.len()];
                    for (x, a) in ls.pl.iter().enumerate() {
                        let im = a.l.conj_mul_im::<F>(a.p);
                        for (gz, &(qa, qb, _)) in g.iter_mut().zip(&zz) {
                            *gz = if ((x >> qa) ^ (x >> qb)) & 1 == 0 { gz.add(im) } else { gz.sub(im) };
                        }
                    }
                    for (gz, (_, _, angle)) in g.iter().zip(&zz) {
                        for l in 0..W {
                            angle.accumulate(gz.0[l], p.params, xs[l], &mut s.dparams, dx[l]);
                        }
                    }
                }
                match &p.diags[si] {
                    PrepDiag::Signs(d) => scale_signs_pl(&mut ls.pl, d),
                    PrepDiag::Phases(d) => {
                        for (a, ph) in ls.pl.iter_mut().zip(d) {
                            let ph = C::splat(ph.re, -ph.im);
                            a.p = a.p.mul::<F>(ph);
                            a.l = a.l.mul::<F>(ph);
                        }
                    }
                    _ => {
                        let mul = |a: &mut PL, l, ph| {
                            mul_lane(&mut a.p, l, ph);
                            mul_lane(&mut a.l, l, ph);
                        };
                        per_sample_diag(p, s, &mut ls.pl, mul, d, xs, true)
                    }
                }
            }
            Stage::Cnot(ctl, t) => cnot(&mut ls.pl, *ctl, *t),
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

/// ψ and λ = O_c ψ side by side into `ls.pl`, O_c = Σ_k cot_k O_k.
#[inline(always)]
fn init_lambda<const F: bool>(p: &Prepared, s: &mut Scratch, ls: &mut Lanes, cot: &[V]) {
    let c = p.circuit;
    match &c.obs_diag {
        Some(d) => {
            for (x, (a, dst)) in ls.psi.iter().zip(ls.pl.iter_mut()).enumerate() {
                let mut w = V::ZERO;
                for (ck, dk) in cot.iter().zip(d) {
                    w = ck.fma::<F>(V::splat(dk[x]), w);
                }
                *dst = PL { p: *a, l: a.scale(w) };
            }
        }
        None => {
            for (a, dst) in ls.psi.iter().zip(ls.pl.iter_mut()) {
                dst.p = *a;
            }
            for l in 0..W {
                lane_to_scalar(&ls.psi, l, &mut s.psi);
                s.lam.fill(C64::new(0.0, 0.0));
                for (ck, o) in cot.iter().zip(c.observables()) {
                    for (coef, ps) in &o.terms {
                        ps.apply_add(ck.0[l] * coef, &s.psi, &mut s.lam);
                    }
                }
                for (dst, v) in ls.pl.iter_mut().zip(&s.lam) {
                    (dst.l.re.0[l], dst.l.im.0[l]) = (v.re, v.im);
                }
            }
        }
    }
}
