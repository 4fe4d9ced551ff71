//! The fused sweeps one sample at a time: the kernel above [`crate::quantum::batch::LANES_MAX_QUBITS`]
//! qubits, and the plainest form of the stage-by-stage algorithm of `adjoint.md` (it starts
//! from |0…0⟩ and undoes every block, with none of the lane kernel's shortcuts).

use num_complex::Complex64 as C64;

use super::compile::Stage;
use super::prepared::{block_matrix, diag_phases, prefix_grads, PrepDiag, Prepared, Scratch};
use crate::quantum::gates::{apply_1q, dagger, Angle, M2};
use crate::quantum::unitary::apply_2q;

/// CNOT on a state vector.
pub(in crate::quantum) fn cnot(psi: &mut [C64], ctl: usize, t: usize) {
    for x in 0..psi.len() {
        if (x >> ctl) & 1 == 1 && (x >> t) & 1 == 0 {
            psi.swap(x, x | (1 << t));
        }
    }
}

/// Multiply by a diagonal (`conj`: by its complex conjugate).
fn scale(psi: &mut [C64], d: &PrepDiag, tmp: &[C64], conj: bool) {
    let c = |v: C64| if conj { v.conj() } else { v };
    match d {
        PrepDiag::Signs(d) => psi.iter_mut().zip(d).for_each(|(v, d)| *v *= *d),
        PrepDiag::Phases(d) => psi.iter_mut().zip(d).for_each(|(v, d)| *v *= c(*d)),
        _ => psi.iter_mut().zip(tmp).for_each(|(v, d)| *v *= c(*d)),
    }
}

/// Forward sweep of one sample into `s.psi`; writes **h** into `h`.
pub(in crate::quantum) fn forward_one(
    p: &Prepared,
    s: &mut Scratch,
    inputs: &[f64],
    h: &mut [f64],
) {
    let c = p.circuit;
    let n = c.num_qubits();
    s.psi.fill(C64::new(0.0, 0.0));
    s.psi[0] = C64::new(1.0, 0.0);
    for (si, st) in c.schedule().stages.iter().enumerate() {
        match st {
            Stage::Singles(bs) => {
                for b in bs {
                    let cs = &mut s.cs[b.prefix_slot..b.prefix_slot + b.split];
                    let u = block_matrix(p, b, inputs, cs);
                    s.us[b.slot] = u;
                    apply_1q(&mut s.psi, b.q, &u);
                }
            }
            Stage::Diag(d) => {
                if matches!(p.diags[si], PrepDiag::PerSample) {
                    diag_phases(n, d, p.params, inputs, &mut s.tmp);
                }
                scale(&mut s.psi, &p.diags[si], &s.tmp, false);
            }
            Stage::Cnot(ctl, t) => cnot(&mut s.psi, *ctl, *t),
            Stage::Dense(d) => apply_2q(&mut s.psi, d.a, d.b, &d.m),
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

/// Adjoint sweep of one sample after `forward_one`; `cot` is ∂L/∂h for this sample.
pub(in crate::quantum) fn backward_one(
    p: &Prepared,
    s: &mut Scratch,
    inputs: &[f64],
    cot: &[f64],
    dinputs: &mut [f64],
) {
    let c = p.circuit;
    // λ = O_c ψ with O_c = Σ_k cot_k O_k.
    match &c.obs_diag {
        Some(d) => {
            s.wdiag.fill(0.0);
            for (ck, dk) in cot.iter().zip(d) {
                s.wdiag.iter_mut().zip(dk).for_each(|(w, v)| *w += ck * v);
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
    backward_stages(p, s, c.schedule().stages.len(), inputs, dinputs);
}

/// The adjoint sweep over stages `0..end` (in reverse) from `s.psi` and `s.lam` in the
/// frame after stage `end − 1`; block matrices in `s.us`.
fn backward_stages(p: &Prepared, s: &mut Scratch, end: usize, inputs: &[f64], dinputs: &mut [f64]) {
    let n = p.circuit.num_qubits();
    for (si, st) in p.circuit.schedule().stages[..end].iter().enumerate().rev() {
        match st {
            Stage::Singles(bs) => {
                for b in bs.iter().rev() {
                    let ud = dagger(&s.us[b.slot]);
                    let tau = single_back(&mut s.psi, &mut s.lam, b.q, &ud);
                    let ts = &mut s.tau_sum[b.slot];
                    (0..3).for_each(|i| ts[i] += tau[i]);
                    if b.split > 0 {
                        let cs = &s.cs[b.prefix_slot..b.prefix_slot + b.split];
                        prefix_grads(p, b, cs, tau, inputs, &mut s.dparams, dinputs);
                    }
                }
            }
            Stage::Diag(d) => {
                for &(a, bq, angle) in &d.zz {
                    if matches!(angle, Angle::Const(_)) {
                        continue;
                    }
                    let mut g = 0.0;
                    for (x, (l, v)) in s.lam.iter().zip(&s.psi).enumerate() {
                        let im = (l.conj() * v).im;
                        g += if ((x >> a) ^ (x >> bq)) & 1 == 0 {
                            im
                        } else {
                            -im
                        };
                    }
                    angle.accumulate(g, p.params, inputs, &mut s.dparams, dinputs);
                }
                if matches!(p.diags[si], PrepDiag::PerSample) {
                    diag_phases(n, d, p.params, inputs, &mut s.tmp);
                }
                scale(&mut s.psi, &p.diags[si], &s.tmp, true);
                scale(&mut s.lam, &p.diags[si], &s.tmp, true);
            }
            Stage::Cnot(ctl, t) => {
                cnot(&mut s.psi, *ctl, *t);
                cnot(&mut s.lam, *ctl, *t);
            }
            Stage::Dense(d) => {
                apply_2q(&mut s.psi, d.a, d.b, &d.md);
                apply_2q(&mut s.lam, d.a, d.b, &d.md);
            }
        }
    }
}

/// Parameter gradients of the batch-constant leading stages (`Schedule::const_prefix`)
/// from Λ = Σ_samples λ in the frame after them: τ is linear in λ and ψ is the same for
/// every sample there, so one sweep of (ψ_const, Λ) gives the sum over the batch.
pub(in crate::quantum) fn const_prefix_grads(p: &Prepared, lam_sum: Vec<C64>) -> Vec<f64> {
    let c = p.circuit;
    let mut s = Scratch::new(c);
    s.psi.copy_from_slice(&p.psi_const);
    s.lam = lam_sum;
    for b in c.schedule().singles() {
        s.us[b.slot] = p.singles[b.slot].suffix;
    }
    backward_stages(p, &mut s, c.schedule().const_prefix, &[], &mut []);
    p.suffix_grads(&mut s);
    s.dparams
}

/// One pass over qubit `q`'s amplitude pairs: τ_P = Im⟨λ|P_q|ψ⟩ for P = X, Y, Z, then
/// ψ ← U†ψ, λ ← U†λ.
#[inline]
fn single_back(psi: &mut [C64], lam: &mut [C64], q: usize, ud: &M2) -> [f64; 3] {
    let stride = 1usize << q;
    let (mut tx, mut ty, mut tz) = (0.0, 0.0, 0.0);
    for (pb, lb) in psi
        .chunks_exact_mut(2 * stride)
        .zip(lam.chunks_exact_mut(2 * stride))
    {
        let (p_lo, p_hi) = pb.split_at_mut(stride);
        let (l_lo, l_hi) = lb.split_at_mut(stride);
        for (((p0, p1), l0), l1) in p_lo.iter_mut().zip(p_hi).zip(l_lo).zip(l_hi) {
            let a = l0.conj() * *p1;
            let b = l1.conj() * *p0;
            tx += a.im + b.im;
            ty += b.re - a.re;
            tz += (l0.conj() * *p0).im - (l1.conj() * *p1).im;
            (*p0, *p1) = (ud[0] * *p0 + ud[1] * *p1, ud[2] * *p0 + ud[3] * *p1);
            (*l0, *l1) = (ud[0] * *l0 + ud[1] * *l1, ud[2] * *l0 + ud[3] * *l1);
        }
    }
    [tx, ty, tz]
}
