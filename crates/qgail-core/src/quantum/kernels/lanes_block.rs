//! Per-lane block matrices and encoding-gate gradients for the lane kernels: the prefix
//! rotations of a fused block from each lane's input (sines and cosines lane-wise), and
//! the τ recursion of `adjoint.md` back across them.

#![allow(clippy::needless_range_loop)] // explicit lane loops are what vectorises

use super::compile::{Op1, Single};
use super::lanes::{C, M, V, W};
use super::lanes_ops::Tau;
use super::prepared::Prepared;
use super::trig::sin_cos_lanes;
use crate::quantum::gates::Axis;

/// Per-lane fused matrix of a single-qubit block: prefix ops from the lanes' inputs
/// (half-angle cos/sin stored in `cs`), times the batch-constant suffix.
#[inline(always)]
pub(in crate::quantum) fn block_lanes<const F: bool>(
    p: &Prepared,
    b: &Single,
    cs: &mut [(V, V)],
    xs: &[&[f64]; W],
    u: &mut M,
) {
    let suf = &p.singles[b.slot].suffix;
    if b.split == 0 {
        *u = suf.map(|e| C::splat(e.re, e.im));
        return;
    }
    // m = identity, then m ← G m for each prefix op.
    let mut m: M = [C::splat(1.0, 0.0), C::ZERO, C::ZERO, C::splat(1.0, 0.0)];
    for (k, op) in b.ops[..b.split].iter().enumerate() {
        let (c, s) = match op {
            Op1::Rot(_, a) => {
                let half: [f64; W] = std::array::from_fn(|l| 0.5 * a.value(p.params, xs[l]));
                let (s, c) = sin_cos_lanes(&half);
                (V(c), V(s))
            }
            _ => (V::ONE, V::ZERO),
        };
        cs[k] = (c, s);
        let [r00, r01, r10, r11] = m;
        m = match op {
            // diag(c − is, c + is)
            Op1::Rot(Axis::Z, _) => {
                let (e0, e1) = (
                    C {
                        re: c,
                        im: s.negate(),
                    },
                    C { re: c, im: s },
                );
                [
                    e0.cmul::<F>(r00),
                    e0.cmul::<F>(r01),
                    e1.cmul::<F>(r10),
                    e1.cmul::<F>(r11),
                ]
            }
            // [[c, −s], [s, c]]
            Op1::Rot(Axis::Y, _) => {
                let ns = s.negate();
                [
                    lin::<F>(r00, r10, c, ns),
                    lin::<F>(r01, r11, c, ns),
                    lin::<F>(r00, r10, s, c),
                    lin::<F>(r01, r11, s, c),
                ]
            }
            // [[c, −is], [−is, c]]
            Op1::Rot(Axis::X, _) => [
                rx_row::<F>(r00, r10, c, s),
                rx_row::<F>(r01, r11, c, s),
                rx_row::<F>(r10, r00, c, s),
                rx_row::<F>(r11, r01, c, s),
            ],
            Op1::H => {
                let h = V::splat(std::f64::consts::FRAC_1_SQRT_2);
                let (one, minus) = (V::ONE, V::ONE.negate());
                [
                    lin::<F>(r00, r10, one, one).scale(h),
                    lin::<F>(r01, r11, one, one).scale(h),
                    lin::<F>(r00, r10, one, minus).scale(h),
                    lin::<F>(r01, r11, one, minus).scale(h),
                ]
            }
            Op1::X => [r10, r11, r00, r01],
        };
    }
    // u = suffix · m.
    let s = suf.map(|e| C::splat(e.re, e.im));
    for r in 0..2 {
        for col in 0..2 {
            u[2 * r + col] = s[2 * r].mul_add::<F>(m[col], s[2 * r + 1].cmul::<F>(m[2 + col]));
        }
    }
}

// Helpers are functions, not closures: a closure is compiled without the kernel's
// AVX-512/FMA features and, when not inlined, calls the software fma.

/// `a·x + b·y` for real lane factors.
#[inline(always)]
fn lin<const F: bool>(x: C, y: C, a: V, b: V) -> C {
    C {
        re: a.fma::<F>(x.re, b.times(y.re)),
        im: a.fma::<F>(x.im, b.times(y.im)),
    }
}

/// `c·x − i s·y` = (c x_re + s y_im) + i (c x_im − s y_re).
#[inline(always)]
fn rx_row<const F: bool>(x: C, y: C, c: V, s: V) -> C {
    C {
        re: c.fma::<F>(x.re, s.times(y.im)),
        im: c.fma::<F>(x.im, s.times(y.re).negate()),
    }
}

/// Gradients of the per-sample prefix ops of a block, all lanes at once; τ is in the
/// frame after the block (see `adjoint.md`).
#[inline(always)]
pub(in crate::quantum) fn prefix_grads_lanes(
    p: &Prepared,
    b: &Single,
    cs: &[(V, V)],
    tau: &Tau,
    xs: &[&[f64]; W],
    dparams: &mut [f64],
    dx: &mut [&mut [f64]],
) {
    let cols = &p.singles[b.slot].cols;
    let mut t = [[0.0; W]; 3];
    for (j, col) in cols.iter().enumerate() {
        for i in 0..3 {
            for l in 0..W {
                t[i][l] += col[i] * tau[j].0[l];
            }
        }
    }
    for k in (0..b.split).rev() {
        let op = &b.ops[k];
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
                    let (c, s) = (c.0[l], s.0[l]);
                    let (cf, sf) = (c * c - s * s, 2.0 * c * s);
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
