//! State passes of the lane kernels over `[C]` arrays (one complex per lane per basis
//! state): single-qubit blocks one or two qubits per pass, the read-only pass that
//! measures τ of one or two qubits, the product-state start, diagonals, CNOT and a
//! constant two-qubit unitary.
//!
//! Two blocks on distinct qubits a < b are applied in one pass over the quadruples
//! (x, x+2^a, x+2^b, x+2^a+2^b): the same arithmetic as two passes with half the memory
//! traffic. τ of both qubits is read in one pass too.

use super::lanes::{mat_vec, C, M, V};
use crate::quantum::gates::M4;

/// τ = (τ_X, τ_Y, τ_Z) per lane.
pub(in crate::quantum) type Tau = [V; 3];

pub(in crate::quantum) const TAU0: Tau = [V::ZERO; 3];

// The iteration helpers are macros, not functions taking closures: a closure is compiled
// as a function of its own, without the AVX-512/FMA features of the kernel that calls it,
// and when it is not inlined every `mul_add` becomes a call to the software fma.

/// Runs `$body` with `$x0`, `$x1` bound to every pair (x, x + 2^q) of the slice `$v`.
macro_rules! for_pairs {
    ($v:expr, $q:expr, |$x0:ident, $x1:ident| $body:block) => {{
        let s = 1usize << $q;
        for blk in $v.chunks_exact_mut(2 * s) {
            let (lo, hi) = blk.split_at_mut(s);
            for ($x0, $x1) in lo.iter_mut().zip(hi.iter_mut()) $body
        }
    }};
}

/// Runs `$body` on every quadruple (x, x+2^a, x+2^b, x+2^a+2^b) of `$v`, a < b.
macro_rules! for_quads {
    ($v:expr, $a:expr, $b:expr, |$x0:ident, $x1:ident, $x2:ident, $x3:ident| $body:block) => {{
        let (sa, sb) = (1usize << $a, 1usize << $b);
        debug_assert!(sa < sb);
        for blk in $v.chunks_exact_mut(2 * sb) {
            let (lo, hi) = blk.split_at_mut(sb);
            for (l2, h2) in lo.chunks_exact_mut(2 * sa).zip(hi.chunks_exact_mut(2 * sa)) {
                let (y00, y01) = l2.split_at_mut(sa);
                let (y10, y11) = h2.split_at_mut(sa);
                for ((($x0, $x1), $x2), $x3) in y00.iter_mut().zip(y01.iter_mut()).zip(y10.iter_mut()).zip(y11.iter_mut()) $body
            }
        }
    }};
}

/// Binds `$p0..$p3` and `$l0..$l3` to the quadruple (x, x+2^a, x+2^b, x+2^a+2^b) of the
/// read-only slices `$p` and `$l` for every x, a < b, and runs `$body`.
macro_rules! for_quads_ro {
    ($p:expr, $l:expr, $a:expr, $b:expr, |$p0:ident, $p1:ident, $p2:ident, $p3:ident, $l0:ident, $l1:ident, $l2:ident, $l3:ident| $body:block) => {{
        let (sa, sb) = (1usize << $a, 1usize << $b);
        debug_assert!(sa < sb);
        for (pb, lb) in $p.chunks_exact(2 * sb).zip($l.chunks_exact(2 * sb)) {
            let (plo, phi) = pb.split_at(sb);
            let (llo, lhi) = lb.split_at(sb);
            let quads = plo.chunks_exact(2 * sa).zip(phi.chunks_exact(2 * sa));
            for ((pl2, ph2), (ll2, lh2)) in
                quads.zip(llo.chunks_exact(2 * sa).zip(lhi.chunks_exact(2 * sa)))
            {
                // Slices of exactly `sa` entries, so the indexing below is checked once.
                let (q00, q01, q10, q11) =
                    (&pl2[..sa], &pl2[sa..2 * sa], &ph2[..sa], &ph2[sa..2 * sa]);
                let (m00, m01, m10, m11) =
                    (&ll2[..sa], &ll2[sa..2 * sa], &lh2[..sa], &lh2[sa..2 * sa]);
                for i in 0..sa {
                    let ($p0, $p1, $p2, $p3) = (q00[i], q01[i], q10[i], q11[i]);
                    let ($l0, $l1, $l2, $l3) = (m00[i], m01[i], m10[i], m11[i]);
                    $body
                }
            }
        }
    }};
}

/// ψ ← U ψ on qubit `q`.
#[inline(always)]
pub(in crate::quantum) fn apply1<const F: bool>(psi: &mut [C], q: usize, u: &M) {
    for_pairs!(psi, q, |a, b| {
        (*a, *b) = mat_vec::<F>(u, *a, *b);
    });
}

/// ψ ← (U_b ⊗ U_a) ψ for blocks on qubits a ≠ b, in one pass.
#[inline(always)]
pub(in crate::quantum) fn apply2<const F: bool>(
    psi: &mut [C],
    (a, ua): (usize, &M),
    (b, ub): (usize, &M),
) {
    let ((a, ua), (b, ub)) = if a < b {
        ((a, ua), (b, ub))
    } else {
        ((b, ub), (a, ua))
    };
    for_quads!(psi, a, b, |x0, x1, x2, x3| {
        let (y0, y1) = mat_vec::<F>(ua, *x0, *x1);
        let (y2, y3) = mat_vec::<F>(ua, *x2, *x3);
        (*x0, *x2) = mat_vec::<F>(ub, y0, y2);
        (*x1, *x3) = mat_vec::<F>(ub, y1, y3);
    });
}

/// τ contributions of one pair (0 = bit clear, 1 = bit set) of ψ and λ; `d0`, `d1` are
/// Im(conj λ_x ψ_x) of the pair's two states.
#[inline(always)]
fn tau_pair<const F: bool>(t: &mut Tau, (p0, p1): (C, C), (l0, l1): (C, C), d0: V, d1: V) {
    let a = l0.conj_mul::<F>(p1);
    let b = l1.conj_mul::<F>(p0);
    t[0] = t[0].plus(a.im.plus(b.im));
    t[1] = t[1].plus(b.re.minus(a.re));
    t[2] = t[2].plus(d0.minus(d1));
}

/// τ_P = Im⟨λ|P_q|ψ⟩ of qubit `q` (P = X, Y, Z).
#[inline(always)]
pub(in crate::quantum) fn tau1<const F: bool>(psi: &[C], lam: &[C], q: usize) -> Tau {
    let mut t = TAU0;
    let s = 1usize << q;
    for (pb, lb) in psi.chunks_exact(2 * s).zip(lam.chunks_exact(2 * s)) {
        let (p_lo, p_hi, l_lo, l_hi) = (&pb[..s], &pb[s..2 * s], &lb[..s], &lb[s..2 * s]);
        for i in 0..s {
            let (p0, p1, l0, l1) = (p_lo[i], p_hi[i], l_lo[i], l_hi[i]);
            let (d0, d1) = (l0.conj_mul_im::<F>(p0), l1.conj_mul_im::<F>(p1));
            tau_pair::<F>(&mut t, (p0, p1), (l0, l1), d0, d1);
        }
    }
    t
}

/// τ of qubits a ≠ b in one read-only pass. Returns (τ_a, τ_b).
#[inline(always)]
pub(in crate::quantum) fn tau2<const F: bool>(
    psi: &[C],
    lam: &[C],
    a: usize,
    b: usize,
) -> (Tau, Tau) {
    // Not recursive (a recursive function cannot be inlined into the kernel's build).
    let swapped = a > b;
    let (a, b) = if swapped { (b, a) } else { (a, b) };
    let (mut ta, mut tb) = (TAU0, TAU0);
    for_quads_ro!(psi, lam, a, b, |p0, p1, p2, p3, l0, l1, l2, l3| {
        let d = [
            l0.conj_mul_im::<F>(p0),
            l1.conj_mul_im::<F>(p1),
            l2.conj_mul_im::<F>(p2),
            l3.conj_mul_im::<F>(p3),
        ];
        tau_pair::<F>(&mut ta, (p0, p1), (l0, l1), d[0], d[1]);
        tau_pair::<F>(&mut ta, (p2, p3), (l2, l3), d[2], d[3]);
        tau_pair::<F>(&mut tb, (p0, p2), (l0, l2), d[0], d[2]);
        tau_pair::<F>(&mut tb, (p1, p3), (l1, l3), d[1], d[3]);
    });
    if swapped {
        (tb, ta)
    } else {
        (ta, tb)
    }
}

/// ψ = ⊗_q φ_q with φ_q = (φ_q0, φ_q1) (qubit q is bit q of the index).
#[inline(always)]
pub(in crate::quantum) fn product_state<const F: bool>(psi: &mut [C], phis: &[(C, C)]) {
    psi[0] = C::splat(1.0, 0.0);
    let mut size = 1;
    for (a, b) in phis {
        let (lo, hi) = psi[..2 * size].split_at_mut(size);
        for (x, y) in lo.iter_mut().zip(hi) {
            *y = x.cmul::<F>(*b);
            *x = x.cmul::<F>(*a);
        }
        size *= 2;
    }
}

/// Multiply every amplitude by a ±1 sign.
#[inline(always)]
pub(in crate::quantum) fn scale_signs(v: &mut [C], d: &[f64]) {
    for (a, &s) in v.iter_mut().zip(d) {
        *a = a.scale(V::splat(s));
    }
}

/// A constant two-qubit unitary `m` (indexed by `2·bit_a + bit_b`, `Gate::Unitary2`) on
/// every lane; `unitary::apply_2q` is its one-sample reference.
#[inline(always)]
pub(in crate::quantum) fn dense<const F: bool>(psi: &mut [C], a: usize, b: usize, m: &M4) {
    let mc = m.map(|e| C::splat(e.re, e.im));
    let (ma, mb) = (1usize << a, 1usize << b);
    for x in 0..psi.len() {
        if x & (ma | mb) != 0 {
            continue;
        }
        let idx = [x, x | mb, x | ma, x | ma | mb];
        let v = idx.map(|i| psi[i]);
        for (r, &i) in idx.iter().enumerate() {
            let row = &mc[4 * r..4 * r + 4];
            let acc = row[0].cmul::<F>(v[0]);
            let acc = row[1].mul_add::<F>(v[1], acc);
            let acc = row[2].mul_add::<F>(v[2], acc);
            psi[i] = row[3].mul_add::<F>(v[3], acc);
        }
    }
}

/// CNOT(ctl, t) on any lane array.
#[inline(always)]
pub(in crate::quantum) fn cnot<T>(v: &mut [T], ctl: usize, t: usize) {
    for x in 0..v.len() {
        if (x >> ctl) & 1 == 1 && (x >> t) & 1 == 0 {
            v.swap(x, x | (1 << t));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantum::lanes::W;

    fn lane_mat(seed: f64) -> M {
        std::array::from_fn(|e| C {
            re: V(std::array::from_fn(|l| ((e * W + l) as f64 * seed).sin())),
            im: V(std::array::from_fn(|l| ((e * W + l) as f64 * seed).cos())),
        })
    }

    #[test]
    fn two_blocks_in_one_pass_equal_two_passes() {
        let psi0: Vec<C> = (0..16)
            .map(|x| C {
                re: V(std::array::from_fn(|l| (x * 3 + l) as f64 * 0.1)),
                im: V(std::array::from_fn(|l| 1.0 - (x + l) as f64 * 0.05)),
            })
            .collect();
        let (ua, ub) = (lane_mat(0.37), lane_mat(1.3));
        for (a, b) in [(0, 1), (3, 1), (0, 3), (2, 1)] {
            let (mut one, mut two) = (psi0.clone(), psi0.clone());
            apply2::<true>(&mut one, (a, &ua), (b, &ub));
            apply1::<false>(&mut two, a, &ua);
            apply1::<false>(&mut two, b, &ub);
            for (x, y) in one.iter().zip(&two) {
                for l in 0..W {
                    assert!((x.re.0[l] - y.re.0[l]).abs() < 1e-13);
                    assert!((x.im.0[l] - y.im.0[l]).abs() < 1e-13);
                }
            }
        }
    }
}
