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
use super::prepared::{block_matrix_from_cs, prefix_grads, prefix_half_angles, Prepared, Scratch};
use super::product_terms::ProductTerms;

fn blocks<'a>(p: &'a Prepared) -> &'a [Single] {
    match p.circuit.schedule().stages.first() {
        Some(Stage::Singles(bs)) => bs,
        _ => &[],
    }
}

fn terms<'a>(p: &'a Prepared) -> &'a ProductTerms {
    p.circuit
        .product_terms
        .as_ref()
        .expect("the product kernel runs only on product circuits, which list their terms")
}

/// Bloch vectors of every qubit into `s.bloch`; block matrices into `s.us`.
fn bloch(p: &Prepared, s: &mut Scratch, inputs: &[f64]) {
    s.bloch.fill([0.0, 0.0, 1.0]);
    prefix_half_angles(p, blocks(p), inputs, &mut s.cs);
    for b in blocks(p) {
        let u = block_matrix_from_cs(p, b, &s.cs[b.prefix_slot..b.prefix_slot + b.split]);
        s.us[b.slot] = u;
        let (a0, a1) = (u[0], u[2]);
        let z = a0.conj() * a1;
        s.bloch[b.q] = [2.0 * z.re, 2.0 * z.im, a0.norm_sqr() - a1.norm_sqr()];
    }
}

/// **h** of one sample.
pub(in crate::quantum) fn forward_one(
    p: &Prepared,
    s: &mut Scratch,
    inputs: &[f64],
    h: &mut [f64],
) {
    bloch(p, s, inputs);
    for (hk, ts) in h.iter_mut().zip(&terms(p).by_obs) {
        *hk = ts
            .iter()
            .map(|t| t.coef * t.product(&s.bloch, usize::MAX))
            .sum();
    }
}

/// The adjoint sweep of one sample after `forward_one` (it reads `s.bloch` and `s.cs`).
pub(in crate::quantum) fn backward_one(
    p: &Prepared,
    s: &mut Scratch,
    inputs: &[f64],
    cot: &[f64],
    dinputs: &mut [f64],
) {
    let terms = terms(p);
    for b in blocks(p) {
        let q = b.q;
        let mut tau = [0.0; 3];
        for &(k, ti, a) in &terms.by_qubit[q] {
            let term = &terms.by_obs[k][ti];
            let w = cot[k] * term.coef * term.product(&s.bloch, q);
            for (qq, t) in tau.iter_mut().enumerate() {
                if qq != a {
                    let bb = 3 - a - qq;
                    let eps = if (qq + 3 - a) % 3 == 1 { 1.0 } else { -1.0 };
                    *t += w * eps * s.bloch[q][bb];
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
