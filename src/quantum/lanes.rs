//! The same forward and adjoint sweeps as [`super::batch`], run on `W` samples at once:
//! every amplitude is stored as `[f64; W]` (real and imaginary parts apart), one lane per
//! sample, so the state loops are plain element-wise loops that the compiler turns into
//! SIMD (AVX-512 or AVX2+FMA when the CPU has it, chosen at run time). Per-sample 2×2 matrices and
//! the encoding-gate gradients are computed per lane with the scalar helpers. A chunk
//! whose length is not a multiple of `W` pads the last group by repeating its last sample
//! with a zero cotangent; padded lanes are discarded.

#![allow(clippy::needless_range_loop)] // explicit lane loops are what vectorises
use num_complex::Complex64 as C64;

use super::circuit::Block;
use super::gates::Angle;
use super::lanes_block::{block_lanes, prefix_grads_lanes};
use super::prepared::{diag_phases, PrepDiag, Prepared, Scratch};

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
                fma::<F>(
                    -u[1][l],
                    a_i[l],
                    fma::<F>(u[2][l], b_r[l], -u[3][l] * b_i[l]),
                ),
            );
            x0i[l] = fma::<F>(
                u[0][l],
                a_i[l],
                fma::<F>(u[1][l], a_r[l], fma::<F>(u[2][l], b_i[l], u[3][l] * b_r[l])),
            );
            x1r[l] = fma::<F>(
                u[4][l],
                a_r[l],
                fma::<F>(
                    -u[5][l],
                    a_i[l],
                    fma::<F>(u[6][l], b_r[l], -u[7][l] * b_i[l]),
                ),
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
fn back<const F: bool>(
    re: &mut [L],
    im: &mut [L],
    lre: &mut [L],
    lim: &mut [L],
    q: usize,
    ud: &[L; 8],
) -> [L; 3] {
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
            tz[l] += fma::<F>(l0r[l], p0i[l], -l0i[l] * p0r[l])
                - fma::<F>(l1r[l], p1i[l], -l1i[l] * p1r[l]);
        }
        let mut o = [[0.0; W]; 8];
        for l in 0..W {
            o[0][l] = fma::<F>(
                ud[0][l],
                p0r[l],
                fma::<F>(
                    -ud[1][l],
                    p0i[l],
                    fma::<F>(ud[2][l], p1r[l], -ud[3][l] * p1i[l]),
                ),
            );
            o[1][l] = fma::<F>(
                ud[0][l],
                p0i[l],
                fma::<F>(
                    ud[1][l],
                    p0r[l],
                    fma::<F>(ud[2][l], p1i[l], ud[3][l] * p1r[l]),
                ),
            );
            o[2][l] = fma::<F>(
                ud[4][l],
                p0r[l],
                fma::<F>(
                    -ud[5][l],
                    p0i[l],
                    fma::<F>(ud[6][l], p1r[l], -ud[7][l] * p1i[l]),
                ),
            );
            o[3][l] = fma::<F>(
                ud[4][l],
                p0i[l],
                fma::<F>(
                    ud[5][l],
                    p0r[l],
                    fma::<F>(ud[6][l], p1i[l], ud[7][l] * p1r[l]),
                ),
            );
            o[4][l] = fma::<F>(
                ud[0][l],
                l0r[l],
                fma::<F>(
                    -ud[1][l],
                    l0i[l],
                    fma::<F>(ud[2][l], l1r[l], -ud[3][l] * l1i[l]),
                ),
            );
            o[5][l] = fma::<F>(
                ud[0][l],
                l0i[l],
                fma::<F>(
                    ud[1][l],
                    l0r[l],
                    fma::<F>(ud[2][l], l1i[l], ud[3][l] * l1r[l]),
                ),
            );
            o[6][l] = fma::<F>(
                ud[4][l],
                l0r[l],
                fma::<F>(
                    -ud[5][l],
                    l0i[l],
                    fma::<F>(ud[6][l], l1r[l], -ud[7][l] * l1i[l]),
                ),
            );
            o[7][l] = fma::<F>(
                ud[4][l],
                l0i[l],
                fma::<F>(
                    ud[5][l],
                    l0r[l],
                    fma::<F>(ud[6][l], l1i[l], ud[7][l] * l1r[l]),
                ),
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

/// Forward sweep of the lanes; `xs[l]` is lane l's input row. Leaves ψ in `ls`.
#[inline(always)]
pub(super) fn forward_lanes<const F: bool>(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    xs: &[&[f64]; W],
    h: &mut [L],
) {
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
pub(super) fn backward_lanes<const F: bool>(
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
                        let sign = if ((x >> a) ^ (x >> bq)) & 1 == 0 {
                            1.0
                        } else {
                            -1.0
                        };
                        for l in 0..W {
                            g[l] +=
                                sign * (ls.lre[x][l] * ls.im[x][l] - ls.lim[x][l] * ls.re[x][l]);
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

pub(super) use super::lanes_chunk::{forward_chunk, vjp_chunk};
