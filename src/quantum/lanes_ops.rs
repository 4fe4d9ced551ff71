//! State passes of the lane kernels over `[C]` arrays (one complex per lane per basis
//! state): single-qubit blocks one or two qubits per pass, the adjoint pass that measures
//! τ and undoes the blocks, the product-state start, diagonals and CNOT.
//!
//! Two blocks on distinct qubits a < b are applied in one pass over the quadruples
//! (x, x+2^a, x+2^b, x+2^a+2^b): the same arithmetic as two passes with half the memory
//! traffic. In the adjoint pass both τ vectors are taken in the frame after both blocks,
//! which is allowed because the blocks commute (`adjoint.md`).

use super::lanes::{mat_vec, C, M, V};

/// τ = (τ_X, τ_Y, τ_Z) per lane.
pub(super) type Tau = [V; 3];

pub(super) const TAU0: Tau = [V::ZERO; 3];

/// Calls `f` on every pair (x, x + 2^q) of `v`.
#[inline(always)]
fn pairs<T>(v: &mut [T], q: usize, mut f: impl FnMut(&mut T, &mut T)) {
    let s = 1usize << q;
    for blk in v.chunks_exact_mut(2 * s) {
        let (lo, hi) = blk.split_at_mut(s);
        lo.iter_mut().zip(hi).for_each(|(a, b)| f(a, b));
    }
}

/// Calls `f` on every quadruple (x, x+2^a, x+2^b, x+2^a+2^b) of `v`, a < b.
#[inline(always)]
fn quads<T>(v: &mut [T], a: usize, b: usize, mut f: impl FnMut([&mut T; 4])) {
    debug_assert!(a < b);
    let (sa, sb) = (1usize << a, 1usize << b);
    for blk in v.chunks_exact_mut(2 * sb) {
        let (lo, hi) = blk.split_at_mut(sb);
        for (l2, h2) in lo.chunks_exact_mut(2 * sa).zip(hi.chunks_exact_mut(2 * sa)) {
            let (x00, x01) = l2.split_at_mut(sa);
            let (x10, x11) = h2.split_at_mut(sa);
            for (((p, q), r), s) in x00.iter_mut().zip(x01).zip(x10).zip(x11) {
                f([p, q, r, s]);
            }
        }
    }
}

/// A basis-state amplitude of ψ and of λ side by side (the adjoint passes touch both).
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub(super) struct PL {
    pub p: C,
    pub l: C,
}

/// ψ ← U ψ on qubit `q`.
#[inline(always)]
pub(super) fn apply1<const F: bool>(psi: &mut [C], q: usize, u: &M) {
    pairs(psi, q, |a, b| (*a, *b) = mat_vec::<F>(u, *a, *b));
}

/// ψ ← (U_b ⊗ U_a) ψ for blocks on qubits a ≠ b, in one pass.
#[inline(always)]
pub(super) fn apply2<const F: bool>(psi: &mut [C], (a, ua): (usize, &M), (b, ub): (usize, &M)) {
    let ((a, ua), (b, ub)) = if a < b { ((a, ua), (b, ub)) } else { ((b, ub), (a, ua)) };
    quads(psi, a, b, |[x0, x1, x2, x3]| {
        let (y0, y1) = mat_vec::<F>(ua, *x0, *x1);
        let (y2, y3) = mat_vec::<F>(ua, *x2, *x3);
        (*x0, *x2) = mat_vec::<F>(ub, y0, y2);
        (*x1, *x3) = mat_vec::<F>(ub, y1, y3);
    });
}

/// τ contributions of one pair (0 = bit clear, 1 = bit set) of ψ and λ; `d0`, `d1` are
/// Im(conj λ_x ψ_x) of the pair's two states.
#[inline(always)]
fn tau_pair<const F: bool>(t: &mut Tau, x0: &PL, x1: &PL, d0: V, d1: V) {
    let a = x0.l.conj_mul::<F>(x1.p);
    let b = x1.l.conj_mul::<F>(x0.p);
    t[0] = t[0].add(a.im.add(b.im));
    t[1] = t[1].add(b.re.sub(a.re));
    t[2] = t[2].add(d0.sub(d1));
}

#[inline(always)]
fn undo<const F: bool>(x0: &mut PL, x1: &mut PL, ud: &M) {
    (x0.p, x1.p) = mat_vec::<F>(ud, x0.p, x1.p);
    (x0.l, x1.l) = mat_vec::<F>(ud, x0.l, x1.l);
}

/// τ of qubit `q` (τ_P = Im⟨λ|P_q|ψ⟩), then ψ ← U†ψ and λ ← U†λ when `ud` is given.
#[inline(always)]
pub(super) fn back1<const F: bool>(v: &mut [PL], q: usize, ud: Option<&M>) -> Tau {
    let mut t = TAU0;
    pairs(v, q, |x0, x1| {
        let (d0, d1) = (x0.l.conj_mul_im::<F>(x0.p), x1.l.conj_mul_im::<F>(x1.p));
        tau_pair::<F>(&mut t, x0, x1, d0, d1);
        if let Some(ud) = ud {
            undo::<F>(x0, x1, ud);
        }
    });
    t
}

/// τ of qubits a ≠ b, both in the frame after both blocks, then (when `ud` = (U_a†, U_b†)
/// is given) the two blocks undone: ψ ← (U_b ⊗ U_a)†ψ, λ likewise. Returns (τ_a, τ_b).
#[inline(always)]
pub(super) fn back2<const F: bool>(
    v: &mut [PL],
    a: usize,
    b: usize,
    ud: Option<(&M, &M)>,
) -> (Tau, Tau) {
    if a > b {
        let (tb, ta) = back2::<F>(v, b, a, ud.map(|(x, y)| (y, x)));
        return (ta, tb);
    }
    let (mut ta, mut tb) = (TAU0, TAU0);
    quads(v, a, b, |[x0, x1, x2, x3]| {
        let d = [&*x0, &*x1, &*x2, &*x3].map(|x| x.l.conj_mul_im::<F>(x.p));
        tau_pair::<F>(&mut ta, x0, x1, d[0], d[1]);
        tau_pair::<F>(&mut ta, x2, x3, d[2], d[3]);
        tau_pair::<F>(&mut tb, x0, x2, d[0], d[2]);
        tau_pair::<F>(&mut tb, x1, x3, d[1], d[3]);
        if let Some((uda, udb)) = ud {
            undo::<F>(x0, x1, uda);
            undo::<F>(x2, x3, uda);
            undo::<F>(x0, x2, udb);
            undo::<F>(x1, x3, udb);
        }
    });
    (ta, tb)
}

/// ψ = ⊗_q φ_q with φ_q = (φ_q0, φ_q1) (qubit q is bit q of the index).
#[inline(always)]
pub(super) fn product_state<const F: bool>(psi: &mut [C], phis: &[(C, C)]) {
    psi[0] = C::splat(1.0, 0.0);
    let mut size = 1;
    for (a, b) in phis {
        let (lo, hi) = psi[..2 * size].split_at_mut(size);
        for (x, y) in lo.iter_mut().zip(hi) {
            *y = x.mul::<F>(*b);
            *x = x.mul::<F>(*a);
        }
        size *= 2;
    }
}

/// Multiply every amplitude by a ±1 sign.
#[inline(always)]
pub(super) fn scale_signs(v: &mut [C], d: &[f64]) {
    for (a, &s) in v.iter_mut().zip(d) {
        *a = a.scale(V::splat(s));
    }
}

/// Multiply ψ and λ by ±1 signs.
#[inline(always)]
pub(super) fn scale_signs_pl(v: &mut [PL], d: &[f64]) {
    for (a, &s) in v.iter_mut().zip(d) {
        let s = V::splat(s);
        a.p = a.p.scale(s);
        a.l = a.l.scale(s);
    }
}

/// CNOT(ctl, t) on any lane array.
#[inline(always)]
pub(super) fn cnot<T>(v: &mut [T], ctl: usize, t: usize) {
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
