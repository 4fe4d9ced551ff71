//! The same forward and adjoint sweeps as [`super::batch`], run on `W` samples at once:
//! every amplitude is stored as `[f64; W]` (real and imaginary parts apart), one lane per
//! sample, so the state loops are plain element-wise loops that the compiler turns into
//! SIMD (AVX-512 or AVX2+FMA when the CPU has it, chosen at run time). Per-sample 2×2 matrices and
//! the encoding-gate gradients are computed per lane with the scalar helpers. A chunk
//! whose length is not a multiple of `W` pads the last group by repeating its last sample
//! with a zero cotangent; padded lanes are discarded.

#![allow(clippy::needless_range_loop)] // explicit lane loops are what vectorises
use num_complex::Complex64 as C64;

use super::batch::{diag_phases, PrepDiag, Prepared, Scratch};
use super::circuit::{Block, Op1};
use super::gates::{Angle, Axis};
use super::trig::sin_cos_lanes;

/// Samples per SIMD group.
pub const W: usize = 8;
type L = [f64; W];

/// Lane-major scratch buffers of one chunk.
pub(super) struct Lanes {
    re: Vec<L>,
    im: Vec<L>,
    lre: Vec<L>,
    lim: Vec<L>,
    /// Per single block: the matrix entries (re, im) × 4, per lane.
    us: Vec<[L; 8]>,
    /// Per prefix op: the half-angle (cos, sin) per lane.
    cs: Vec<(L, L)>,
    w: Vec<L>,
}

impl Lanes {
    pub(super) fn new(p: &Prepared) -> Self {
        let c = p.circuit;
        let dim = 1 << c.num_qubits();
        Self {
            re: vec![[0.0; W]; dim],
            im: vec![[0.0; W]; dim],
            lre: vec![[0.0; W]; dim],
            lim: vec![[0.0; W]; dim],
            us: vec![[[0.0; W]; 8]; c.n_single],
            cs: vec![([1.0; W], [0.0; W]); c.n_prefix],
            w: vec![[0.0; W]; dim],
        }
    }
}

/// The instruction set the lane kernels were built for, picked at run time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Simd {
    Avx512,
    Avx2,
    None,
}

/// The best available build of the kernels on this CPU.
pub fn simd_level() -> Simd {
    #[cfg(target_arch = "x86_64")]
    {
        let (avx2, fma) = (
            std::is_x86_feature_detected!("avx2"),
            std::is_x86_feature_detected!("fma"),
        );
        if avx2 && fma && std::is_x86_feature_detected!("avx512f") {
            return Simd::Avx512;
        }
        if avx2 && fma {
            return Simd::Avx2;
        }
    }
    Simd::None
}

/// `a·b + c`, fused when the build has FMA (`F`), plain otherwise (so the portable build
/// never calls the slow software `fma`).
#[inline(always)]
fn fma<const F: bool>(a: f64, b: f64, c: f64) -> f64 {
    if F {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// `ψ ← U ψ` on qubit `q`, a different `U` per lane.
#[inline(always)]
fn apply<const F: bool>(re: &mut [L], im: &mut [L], q: usize, u: &[L; 8]) {
    let stride = 1usize << q;
    let half = re.len() / 2;
    for j in 0..half {
        let i0 = ((j >> q) << (q + 1)) | (j & (stride - 1));
        let i1 = i0 | stride;
        let (a_r, a_i, b_r, b_i) = (re[i0], im[i0], re[i1], im[i1]);
        let (mut x0r, mut x0i, mut x1r, mut x1i) = ([0.0; W], [0.0; W], [0.0; W], [0.0; W]);
        for l in 0..W {
            x0r[l] = fma::<F>(
                u[0][l],
                a_r[l],
                fma::<F>(-u[1][l], a_i[l], fma::<F>(u[2][l], b_r[l], -u[3][l] * b_i[l])),
            );
            x0i[l] = fma::<F>(
                u[0][l],
                a_i[l],
                fma::<F>(u[1][l], a_r[l], fma::<F>(u[2][l], b_i[l], u[3][l] * b_r[l])),
            );
            x1r[l] = fma::<F>(
                u[4][l],
                a_r[l],
                fma::<F>(-u[5][l], a_i[l], fma::<F>(u[6][l], b_r[l], -u[7][l] * b_i[l])),
            );
            x1i[l] = fma::<F>(
                u[4][l],
                a_i[l],
                fma::<F>(u[5][l], a_r[l], fma::<F>(u[6][l], b_i[l], u[7][l] * b_r[l])),
            );
        }
        re[i0] = x0r;
        im[i0] = x0i;
        re[i1] = x1r;
        im[i1] = x1i;
    }
}

/// τ_P = Im⟨λ|P_q|ψ⟩ per lane, then ψ ← U†ψ and λ ← U†λ (`ud` = U†).
#[inline(always)]
fn back<const F: bool>(re: &mut [L], im: &mut [L], lre: &mut [L], lim: &mut [L], q: usize, ud: &[L; 8]) -> [L; 3] {
    let stride = 1usize << q;
    let half = re.len() / 2;
    let (mut tx, mut ty, mut tz) = ([0.0; W], [0.0; W], [0.0; W]);
    for j in 0..half {
        let i0 = ((j >> q) << (q + 1)) | (j & (stride - 1));
        let i1 = i0 | stride;
        let (p0r, p0i, p1r, p1i) = (re[i0], im[i0], re[i1], im[i1]);
        let (l0r, l0i, l1r, l1i) = (lre[i0], lim[i0], lre[i1], lim[i1]);
        for l in 0..W {
            // a = conj(l0) p1, b = conj(l1) p0.
            let (ar, ai) = (
                fma::<F>(l0r[l], p1r[l], l0i[l] * p1i[l]),
                fma::<F>(l0r[l], p1i[l], -l0i[l] * p1r[l]),
            );
            let (br, bi) = (
                fma::<F>(l1r[l], p0r[l], l1i[l] * p0i[l]),
                fma::<F>(l1r[l], p0i[l], -l1i[l] * p0r[l]),
            );
            tx[l] += ai + bi;
            ty[l] += br - ar;
            tz[l] += fma::<F>(l0r[l], p0i[l], -l0i[l] * p0r[l]) - fma::<F>(l1r[l], p1i[l], -l1i[l] * p1r[l]);
        }
        let mut o = [[0.0; W]; 8];
        for l in 0..W {
            o[0][l] = fma::<F>(
                ud[0][l],
                p0r[l],
                fma::<F>(-ud[1][l], p0i[l], fma::<F>(ud[2][l], p1r[l], -ud[3][l] * p1i[l])),
            );
            o[1][l] = fma::<F>(
                ud[0][l],
                p0i[l],
                fma::<F>(ud[1][l], p0r[l], fma::<F>(ud[2][l], p1i[l], ud[3][l] * p1r[l])),
            );
            o[2][l] = fma::<F>(
                ud[4][l],
                p0r[l],
                fma::<F>(-ud[5][l], p0i[l], fma::<F>(ud[6][l], p1r[l], -ud[7][l] * p1i[l])),
            );
            o[3][l] = fma::<F>(
                ud[4][l],
                p0i[l],
                fma::<F>(ud[5][l], p0r[l], fma::<F>(ud[6][l], p1i[l], ud[7][l] * p1r[l])),
            );
            o[4][l] = fma::<F>(
                ud[0][l],
                l0r[l],
                fma::<F>(-ud[1][l], l0i[l], fma::<F>(ud[2][l], l1r[l], -ud[3][l] * l1i[l])),
            );
            o[5][l] = fma::<F>(
                ud[0][l],
                l0i[l],
                fma::<F>(ud[1][l], l0r[l], fma::<F>(ud[2][l], l1i[l], ud[3][l] * l1r[l])),
            );
            o[6][l] = fma::<F>(
                ud[4][l],
                l0r[l],
                fma::<F>(-ud[5][l], l0i[l], fma::<F>(ud[6][l], l1r[l], -ud[7][l] * l1i[l])),
            );
            o[7][l] = fma::<F>(
                ud[4][l],
                l0i[l],
                fma::<F>(ud[5][l], l0r[l], fma::<F>(ud[6][l], l1i[l], ud[7][l] * l1r[l])),
            );
        }
        re[i0] = o[0];
        im[i0] = o[1];
        re[i1] = o[2];
        im[i1] = o[3];
        lre[i0] = o[4];
        lim[i0] = o[5];
        lre[i1] = o[6];
        lim[i1] = o[7];
    }
    [tx, ty, tz]
}

#[inline(always)]
fn scale_diag(re: &mut [L], im: &mut [L], d: &[C64], conj: bool) {
    for ((r, i), d) in re.iter_mut().zip(im.iter_mut()).zip(d) {
        let (dr, di) = (d.re, if conj { -d.im } else { d.im });
        for l in 0..W {
            let (a, b) = (r[l], i[l]);
            r[l] = a * dr - b * di;
            i[l] = a * di + b * dr;
        }
    }
}

#[inline(always)]
fn swap_cnot(v: &mut [L], ctl: usize, t: usize) {
    for x in 0..v.len() {
        if (x >> ctl) & 1 == 1 && (x >> t) & 1 == 0 {
            v.swap(x, x | (1 << t));
        }
    }
}

fn lane_to_scalar(re: &[L], im: &[L], l: usize, out: &mut [C64]) {
    for (x, o) in out.iter_mut().enumerate() {
        *o = C64::new(re[x][l], im[x][l]);
    }
}

/// Per-lane fused matrix of a single-qubit block: prefix ops from the lanes' inputs
/// (half-angle cos/sin stored in `cs`), times the batch-constant suffix.
#[inline(always)]
fn block_lanes(
    p: &Prepared,
    ops: &[Op1],
    split: usize,
    slot: usize,
    cs: &mut [(L, L)],
    xs: &[&[f64]; W],
    u: &mut [L; 8],
) {
    let suf = &p.singles[slot].suffix;
    if split == 0 {
        for e in 0..4 {
            u[2 * e] = [suf[e].re; W];
            u[2 * e + 1] = [suf[e].im; W];
        }
        return;
    }
    // m = identity, then m ← G m for each prefix op (lanes: real, imaginary parts).
    let mut m = [[0.0; W]; 8];
    m[0] = [1.0; W];
    m[6] = [1.0; W];
    for (k, op) in ops[..split].iter().enumerate() {
        let (c, s) = match op {
            Op1::Rot(_, a) => {
                let mut half = [0.0; W];
                for l in 0..W {
                    half[l] = 0.5 * a.value(p.params, xs[l]);
                }
                let (s, c) = sin_cos_lanes(&half);
                (c, s)
            }
            _ => ([1.0; W], [0.0; W]),
        };
        cs[k] = (c, s);
        let o = m;
        match op {
            Op1::Rot(Axis::Z, _) => {
                // row 0 × (c − i s), row 1 × (c + i s).
                for e in 0..2 {
                    for l in 0..W {
                        let (r0, i0) = (o[2 * e][l], o[2 * e + 1][l]);
                        m[2 * e][l] = r0 * c[l] + i0 * s[l];
                        m[2 * e + 1][l] = i0 * c[l] - r0 * s[l];
                        let (r1, i1) = (o[4 + 2 * e][l], o[5 + 2 * e][l]);
                        m[4 + 2 * e][l] = r1 * c[l] - i1 * s[l];
                        m[5 + 2 * e][l] = i1 * c[l] + r1 * s[l];
                    }
                }
            }
            Op1::Rot(Axis::Y, _) => {
                for j in 0..4 {
                    for l in 0..W {
                        m[j][l] = o[j][l] * c[l] - o[4 + j][l] * s[l];
                        m[4 + j][l] = o[j][l] * s[l] + o[4 + j][l] * c[l];
                    }
                }
            }
            Op1::Rot(Axis::X, _) => {
                // row0' = c row0 − i s row1, row1' = −i s row0 + c row1; −i s (a + ib) = s b − i s a.
                for e in 0..2 {
                    for l in 0..W {
                        let (ar, ai, br, bi) = (o[2 * e][l], o[2 * e + 1][l], o[4 + 2 * e][l], o[5 + 2 * e][l]);
                        m[2 * e][l] = c[l] * ar + s[l] * bi;
                        m[2 * e + 1][l] = c[l] * ai - s[l] * br;
                        m[4 + 2 * e][l] = c[l] * br + s[l] * ai;
                        m[5 + 2 * e][l] = c[l] * bi - s[l] * ar;
                    }
                }
            }
            Op1::H => {
                let h = std::f64::consts::FRAC_1_SQRT_2;
                for j in 0..4 {
                    for l in 0..W {
                        m[j][l] = h * (o[j][l] + o[4 + j][l]);
                        m[4 + j][l] = h * (o[j][l] - o[4 + j][l]);
                    }
                }
            }
            Op1::X => {
                m[..4].copy_from_slice(&o[4..]);
                m[4..].copy_from_slice(&o[..4]);
            }
        }
    }
    // u = suffix · m.
    for r in 0..2 {
        for col in 0..2 {
            let (a0, a1) = (suf[2 * r], suf[2 * r + 1]);
            let (b0r, b0i, b1r, b1i) = (m[2 * col], m[2 * col + 1], m[4 + 2 * col], m[5 + 2 * col]);
            let e = 2 * r + col;
            for l in 0..W {
                u[2 * e][l] = a0.re * b0r[l] - a0.im * b0i[l] + a1.re * b1r[l] - a1.im * b1i[l];
                u[2 * e + 1][l] = a0.re * b0i[l] + a0.im * b0r[l] + a1.re * b1i[l] + a1.im * b1r[l];
            }
        }
    }
}

/// Gradients of the per-sample prefix ops of a block, all lanes at once; τ is in the
/// frame after the block (see `adjoint.md`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn prefix_grads_lanes(
    p: &Prepared,
    ops: &[Op1],
    split: usize,
    slot: usize,
    cs: &[(L, L)],
    tau: &[L; 3],
    xs: &[&[f64]; W],
    dparams: &mut [f64],
    dx: &mut [&mut [f64]],
) {
    let cols = &p.singles[slot].cols;
    let mut t = [[0.0; W]; 3];
    for (j, col) in cols.iter().enumerate() {
        for i in 0..3 {
            for l in 0..W {
                t[i][l] += col[i] * tau[j][l];
            }
        }
    }
    for k in (0..split).rev() {
        let op = &ops[k];
        if let Op1::Rot(axis, a) = op {
            let g = t[*axis as usize];
            for l in 0..W {
                a.accumulate(g[l], p.params, xs[l], dparams, dx[l]);
            }
        }
        if k == 0 {
            break;
        }
        match op {
            Op1::Rot(axis, _) => {
                let (c, s) = &cs[k];
                let (i, j) = match axis {
                    Axis::Z => (0, 1),
                    Axis::X => (1, 2),
                    Axis::Y => (2, 0),
                };
                for l in 0..W {
                    let (cf, sf) = (c[l] * c[l] - s[l] * s[l], 2.0 * c[l] * s[l]);
                    let (a, b) = (t[i][l], t[j][l]);
                    t[i][l] = cf * a + sf * b;
                    t[j][l] = cf * b - sf * a;
                }
            }
            Op1::H => {
                t.swap(0, 2);
                for v in t[1].iter_mut() {
                    *v = -*v;
                }
            }
            Op1::X => {
                for l in 0..W {
                    t[1][l] = -t[1][l];
                    t[2][l] = -t[2][l];
                }
            }
        }
    }
}

/// Forward sweep of the lanes; `xs[l]` is lane l's input row. Leaves ψ in `ls`.
#[inline(always)]
fn forward_lanes<const F: bool>(p: &Prepared, s: &mut Scratch, ls: &mut Lanes, xs: &[&[f64]; W], h: &mut [L]) {
    let c = p.circuit;
    let n = c.num_qubits();
    for v in ls.re.iter_mut().chain(ls.im.iter_mut()) {
        *v = [0.0; W];
    }
    ls.re[0] = [1.0; W];
    for (bi, b) in c.blocks.iter().enumerate() {
        match b {
            Block::Single {
                q,
                ops,
                split,
                slot,
                prefix_slot,
            } => {
                block_lanes(
                    p,
                    ops,
                    *split,
                    *slot,
                    &mut ls.cs[*prefix_slot..*prefix_slot + *split],
                    xs,
                    &mut ls.us[*slot],
                );
                apply::<F>(&mut ls.re, &mut ls.im, *q, &ls.us[*slot]);
            }
            Block::Diag { cz, zz, .. } => match &p.diags[bi] {
                PrepDiag::Signs(d) => {
                    for ((r, i), d) in ls.re.iter_mut().zip(ls.im.iter_mut()).zip(d) {
                        for l in 0..W {
                            r[l] *= d;
                            i[l] *= d;
                        }
                    }
                }
                PrepDiag::Phases(d) => scale_diag(&mut ls.re, &mut ls.im, d, false),
                _ => {
                    for (l, x) in xs.iter().enumerate() {
                        diag_phases(n, cz, zz, p.params, x, &mut s.tmp);
                        for (xi, d) in s.tmp.iter().enumerate() {
                            let (a, bb) = (ls.re[xi][l], ls.im[xi][l]);
                            ls.re[xi][l] = a * d.re - bb * d.im;
                            ls.im[xi][l] = a * d.im + bb * d.re;
                        }
                    }
                }
            },
            Block::Cnot(ctl, t) => {
                swap_cnot(&mut ls.re, *ctl, *t);
                swap_cnot(&mut ls.im, *ctl, *t);
            }
        }
    }
    match &c.obs_diag {
        Some(d) => {
            for (hk, dk) in h.iter_mut().zip(d) {
                let mut acc = [0.0; W];
                for ((r, i), w) in ls.re.iter().zip(&ls.im).zip(dk) {
                    for l in 0..W {
                        acc[l] += (r[l] * r[l] + i[l] * i[l]) * w;
                    }
                }
                *hk = acc;
            }
        }
        None => {
            for l in 0..W {
                lane_to_scalar(&ls.re, &ls.im, l, &mut s.psi);
                for (hk, o) in h.iter_mut().zip(c.observables()) {
                    hk[l] = o.expectation(&s.psi);
                }
            }
        }
    }
}

/// Adjoint sweep of the lanes after `forward_lanes`; `cot[k][l]`, `dx[l]` lane l's input gradient.
#[inline(always)]
fn backward_lanes<const F: bool>(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    xs: &[&[f64]; W],
    cot: &[L],
    dx: &mut [&mut [f64]],
) {
    let c = p.circuit;
    let n = c.num_qubits();
    match &c.obs_diag {
        Some(d) => {
            for v in ls.w.iter_mut() {
                *v = [0.0; W];
            }
            for (ck, dk) in cot.iter().zip(d) {
                for (w, v) in ls.w.iter_mut().zip(dk) {
                    for l in 0..W {
                        w[l] += ck[l] * v;
                    }
                }
            }
            for x in 0..ls.re.len() {
                for l in 0..W {
                    ls.lre[x][l] = ls.w[x][l] * ls.re[x][l];
                    ls.lim[x][l] = ls.w[x][l] * ls.im[x][l];
                }
            }
        }
        None => {
            for l in 0..W {
                lane_to_scalar(&ls.re, &ls.im, l, &mut s.psi);
                s.lam.fill(C64::new(0.0, 0.0));
                for (ck, o) in cot.iter().zip(c.observables()) {
                    for (coef, ps) in &o.terms {
                        ps.apply_add(ck[l] * coef, &s.psi, &mut s.lam);
                    }
                }
                for (x, v) in s.lam.iter().enumerate() {
                    ls.lre[x][l] = v.re;
                    ls.lim[x][l] = v.im;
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
                let u = &ls.us[*slot];
                // U† entries: [conj u00, conj u10, conj u01, conj u11].
                let mut ud = [[0.0; W]; 8];
                for (dst, (src, sign)) in [
                    (0, 1.0),
                    (0, -1.0),
                    (2, 1.0),
                    (2, -1.0),
                    (1, 1.0),
                    (1, -1.0),
                    (3, 1.0),
                    (3, -1.0),
                ]
                .iter()
                .enumerate()
                {
                    let e = 2 * src + usize::from(*sign < 0.0);
                    for l in 0..W {
                        ud[dst][l] = sign * u[e][l];
                    }
                }
                let tau = back::<F>(&mut ls.re, &mut ls.im, &mut ls.lre, &mut ls.lim, *q, &ud);
                let ts = &mut s.tau_sum[*slot];
                for l in 0..W {
                    ts[0] += tau[0][l];
                    ts[1] += tau[1][l];
                    ts[2] += tau[2][l];
                }
                if *split > 0 {
                    let cs = &ls.cs[*prefix_slot..*prefix_slot + *split];
                    prefix_grads_lanes(p, ops, *split, *slot, cs, &tau, xs, &mut s.dparams, dx);
                }
            }
            Block::Diag { cz, zz, .. } => {
                for &(a, bq, angle) in zz {
                    if matches!(angle, Angle::Const(_)) {
                        continue;
                    }
                    let mut g = [0.0; W];
                    for x in 0..ls.re.len() {
                        let sign = if ((x >> a) ^ (x >> bq)) & 1 == 0 { 1.0 } else { -1.0 };
                        for l in 0..W {
                            g[l] += sign * (ls.lre[x][l] * ls.im[x][l] - ls.lim[x][l] * ls.re[x][l]);
                        }
                    }
                    for l in 0..W {
                        angle.accumulate(g[l], p.params, xs[l], &mut s.dparams, dx[l]);
                    }
                }
                match &p.diags[bi] {
                    PrepDiag::Signs(d) => {
                        for x in 0..ls.re.len() {
                            for l in 0..W {
                                ls.re[x][l] *= d[x];
                                ls.im[x][l] *= d[x];
                                ls.lre[x][l] *= d[x];
                                ls.lim[x][l] *= d[x];
                            }
                        }
                    }
                    PrepDiag::Phases(d) => {
                        scale_diag(&mut ls.re, &mut ls.im, d, true);
                        scale_diag(&mut ls.lre, &mut ls.lim, d, true);
                    }
                    _ => {
                        for (l, x) in xs.iter().enumerate() {
                            diag_phases(n, cz, zz, p.params, x, &mut s.tmp);
                            for (xi, d) in s.tmp.iter().enumerate() {
                                let (a, bb) = (ls.re[xi][l], ls.im[xi][l]);
                                ls.re[xi][l] = a * d.re + bb * d.im;
                                ls.im[xi][l] = -a * d.im + bb * d.re;
                                let (a, bb) = (ls.lre[xi][l], ls.lim[xi][l]);
                                ls.lre[xi][l] = a * d.re + bb * d.im;
                                ls.lim[xi][l] = -a * d.im + bb * d.re;
                            }
                        }
                    }
                }
            }
            Block::Cnot(ctl, t) => {
                for v in [&mut ls.re, &mut ls.im, &mut ls.lre, &mut ls.lim] {
                    swap_cnot(v, *ctl, *t);
                }
            }
        }
    }
}

fn row(inputs: &[f64], ni: usize, i: usize) -> &[f64] {
    &inputs[i * ni..(i + 1) * ni]
}

#[inline(always)]
fn forward_chunk_impl<const F: bool>(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    inputs: &[f64],
    first: usize,
    oc: &mut [f64],
) {
    let (ni, k) = (p.circuit.num_inputs(), p.circuit.num_outputs());
    let m = oc.len() / k;
    let mut h = vec![[0.0; W]; k];
    for g in (0..m).step_by(W) {
        let xs: [&[f64]; W] = std::array::from_fn(|l| row(inputs, ni, first + (g + l).min(m - 1)));
        forward_lanes::<F>(p, s, ls, &xs, &mut h);
        for l in 0..W.min(m - g) {
            for (kk, hk) in h.iter().enumerate() {
                oc[(g + l) * k + kk] = hk[l];
            }
        }
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn vjp_chunk_impl<const F: bool>(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    inputs: &[f64],
    cot: &[f64],
    first: usize,
    oc: &mut [f64],
    dc: &mut [f64],
) {
    let (ni, k) = (p.circuit.num_inputs(), p.circuit.num_outputs());
    let m = oc.len() / k;
    let mut h = vec![[0.0; W]; k];
    let mut cl = vec![[0.0; W]; k];
    let mut dxbuf = vec![0.0; W * ni.max(1)];
    for g in (0..m).step_by(W) {
        let active = W.min(m - g);
        let xs: [&[f64]; W] = std::array::from_fn(|l| row(inputs, ni, first + (g + l).min(m - 1)));
        forward_lanes::<F>(p, s, ls, &xs, &mut h);
        for (kk, c) in cl.iter_mut().enumerate() {
            for (l, v) in c.iter_mut().enumerate() {
                *v = if l < active { cot[(first + g + l) * k + kk] } else { 0.0 };
            }
        }
        dxbuf.fill(0.0);
        {
            let mut dxs: [&mut [f64]; W] = std::array::from_fn(|_| &mut [][..]);
            if ni > 0 {
                for (d, chunk) in dxs.iter_mut().zip(dxbuf.chunks_mut(ni)) {
                    *d = chunk;
                }
            }
            backward_lanes::<F>(p, s, ls, &xs, &cl, &mut dxs);
        }
        for l in 0..active {
            for (kk, hk) in h.iter().enumerate() {
                oc[(g + l) * k + kk] = hk[l];
            }
            if ni > 0 {
                dc[(g + l) * ni..(g + l + 1) * ni].copy_from_slice(&dxbuf[l * ni..(l + 1) * ni]);
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn forward_chunk_avx2(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    inputs: &[f64],
    first: usize,
    oc: &mut [f64],
) {
    forward_chunk_impl::<true>(p, s, ls, inputs, first, oc)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn forward_chunk_avx512(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    inputs: &[f64],
    first: usize,
    oc: &mut [f64],
) {
    forward_chunk_impl::<true>(p, s, ls, inputs, first, oc)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn vjp_chunk_avx2(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    inputs: &[f64],
    cot: &[f64],
    first: usize,
    oc: &mut [f64],
    dc: &mut [f64],
) {
    vjp_chunk_impl::<true>(p, s, ls, inputs, cot, first, oc, dc)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn vjp_chunk_avx512(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    inputs: &[f64],
    cot: &[f64],
    first: usize,
    oc: &mut [f64],
    dc: &mut [f64],
) {
    vjp_chunk_impl::<true>(p, s, ls, inputs, cot, first, oc, dc)
}

/// Forward of the samples `first..first + oc.len()/K` into `oc`.
pub(super) fn forward_chunk(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    inputs: &[f64],
    first: usize,
    oc: &mut [f64],
) {
    #[cfg(target_arch = "x86_64")]
    match simd_level() {
        // SAFETY: the CPU supports these features (checked at run time).
        Simd::Avx512 => return unsafe { forward_chunk_avx512(p, s, ls, inputs, first, oc) },
        Simd::Avx2 => return unsafe { forward_chunk_avx2(p, s, ls, inputs, first, oc) },
        Simd::None => {}
    }
    forward_chunk_impl::<false>(p, s, ls, inputs, first, oc)
}

/// Forward and adjoint sweep of a chunk; parameter gradients accumulate in `s`.
#[allow(clippy::too_many_arguments)]
pub(super) fn vjp_chunk(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    inputs: &[f64],
    cot: &[f64],
    first: usize,
    oc: &mut [f64],
    dc: &mut [f64],
) {
    #[cfg(target_arch = "x86_64")]
    match simd_level() {
        // SAFETY: the CPU supports these features (checked at run time).
        Simd::Avx512 => return unsafe { vjp_chunk_avx512(p, s, ls, inputs, cot, first, oc, dc) },
        Simd::Avx2 => return unsafe { vjp_chunk_avx2(p, s, ls, inputs, cot, first, oc, dc) },
        Simd::None => {}
    }
    vjp_chunk_impl::<false>(p, s, ls, inputs, cot, first, oc, dc)
}
