//! Per-lane block matrices and encoding-gate gradients for the lane kernels
//! ([`super::lanes`]): the prefix rotations of a fused block from each lane's input (sines
//! and cosines lane-wise), and the τ recursion of `adjoint.md` across them.

#![allow(clippy::needless_range_loop)] // explicit lane loops are what vectorises

use super::circuit::Op1;
use super::gates::Axis;
use super::lanes::W;
use super::prepared::Prepared;
use super::trig::sin_cos_lanes;

type L = [f64; W];

/// Per-lane fused matrix of a single-qubit block: prefix ops from the lanes' inputs
/// (half-angle cos/sin stored in `cs`), times the batch-constant suffix.
#[inline(always)]
pub(super) fn block_lanes(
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
                        let (ar, ai, br, bi) = (
                            o[2 * e][l],
                            o[2 * e + 1][l],
                            o[4 + 2 * e][l],
                            o[5 + 2 * e][l],
                        );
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
pub(super) fn prefix_grads_lanes(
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
