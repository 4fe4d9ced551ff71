//! The kernel for circuits whose state is a product state: one stage of single-qubit
//! blocks on |0…0⟩ (after compilation has dropped a trailing diagonal that commutes with
//! diagonal observables, `compile.rs`) — the sensor policy's circuit, one encoding and one
//! variational layer on 8 qubits. Nothing of size 2^n is formed.
//!
//! With φ_q = U_q|0⟩ and its Bloch vector r_q = (⟨X⟩, ⟨Y⟩, ⟨Z⟩), a Pauli string P has
//! ⟨P⟩ = ∏_{q ∈ supp P} r_q[P_q]. For the adjoint, τ_q[Q] = Im⟨λ|Q_q|ψ⟩ = Im⟨ψ|O_c Q_q|ψ⟩
//! (λ = O_c ψ); a term P with letter A on q contributes ∏_{r ≠ q} r_r[P_r] · Im⟨φ_q|A Q|φ_q⟩,
//! and A·Q = δ_AQ I + i ε_AQB B gives Im⟨A Q⟩ = ε_AQB r_q[B] (zero when q ∉ supp P).
//! Every block is the last of its qubit, so τ_q is already in the frame after the block.

use super::compile::{Single, Stage};
use super::prepared::{block_matrix, prefix_grads, Prepared, Scratch};
use crate::quantum::observable::PauliString;

/// The letter of P on qubit q: 0 = X, 1 = Y, 2 = Z, `None` for the identity.
fn letter(p: &PauliString, q: usize) -> Option<usize> {
    match ((p.x >> q) & 1, (p.z >> q) & 1) {
        (1, 0) => Some(0),
        (1, 1) => Some(1),
        (0, 1) => Some(2),
        _ => None,
    }
}

fn blocks<'a>(p: &'a Prepared) -> &'a [Single] {
    match p.circuit.schedule().stages.first() {
        Some(Stage::Singles(bs)) => bs,
        _ => &[],
    }
}

/// Bloch vectors of every qubit into `s.bloch`; block matrices into `s.us`.
fn bloch(p: &Prepared, s: &mut Scratch, inputs: &[f64]) {
    s.bloch.fill([0.0, 0.0, 1.0]);
    for b in blocks(p) {
        let cs = &mut s.cs[b.prefix_slot..b.prefix_slot + b.split];
        let u = block_matrix(p, b, inputs, cs);
        s.us[b.slot] = u;
        let (a0, a1) = (u[0], u[2]);
        let z = a0.conj() * a1;
        s.bloch[b.q] = [2.0 * z.re, 2.0 * z.im, a0.norm_sqr() - a1.norm_sqr()];
    }
}

/// ∏_{q ∈ supp P, q ≠ skip} r_q[P_q].
fn product(p: &PauliString, r: &[[f64; 3]], skip: usize) -> f64 {
    (0..r.len())
        .filter(|&q| q != skip)
        .filter_map(|q| letter(p, q).map(|a| r[q][a]))
        .product()
}

/// **h** of one sample.
pub(in crate::quantum) fn forward_one(
    p: &Prepared,
    s: &mut Scratch,
    inputs: &[f64],
    h: &mut [f64],
) {
    bloch(p, s, inputs);
    for (hk, o) in h.iter_mut().zip(p.circuit.observables()) {
        *hk = o
            .terms
            .iter()
            .map(|(c, ps)| c * product(ps, &s.bloch, usize::MAX))
            .sum();
    }
}

/// The adjoint sweep of one sample after `forward_one`.
pub(in crate::quantum) fn backward_one(
    p: &Prepared,
    s: &mut Scratch,
    inputs: &[f64],
    cot: &[f64],
    dinputs: &mut [f64],
) {
    for b in blocks(p) {
        let q = b.q;
        let mut tau = [0.0; 3];
        for (ck, o) in cot.iter().zip(p.circuit.observables()) {
            for (coef, ps) in &o.terms {
                let Some(a) = letter(ps, q) else { continue };
                let w = ck * coef * product(ps, &s.bloch, q);
                for (qq, t) in tau.iter_mut().enumerate() {
                    if qq != a {
                        let bb = 3 - a - qq;
                        let eps = if (qq + 3 - a) % 3 == 1 { 1.0 } else { -1.0 };
                        *t += w * eps * s.bloch[q][bb];
                    }
                }
            }
        }
        let ts = &mut s.tau_sum[b.slot];
        (0..3).for_each(|i| ts[i] += tau[i]);
        if b.split > 0 {
            let cs = &s.cs[b.prefix_slot..b.prefix_slot + b.split];
            prefix_grads(p, b, cs, tau, inputs, &mut s.dparams, dinputs);
        }
    }
}
