//! The reference adjoint VJP: the "plain adjoint sweep" of `adjoint.md`, gate by gate on
//! the gate-by-gate simulator of [`super::state`], with no fusion, no τ frames, no lanes.
//! It is the oracle the fast kernels of [`crate::quantum::batch`] are property-tested against.

use num_complex::Complex64 as C64;

use super::state::{apply_gate, inverse, simulate};
use crate::quantum::batch::Vjp;
use crate::quantum::circuit::Circuit;
use crate::quantum::gates::{Axis, Gate};
use crate::quantum::observable::PauliString;
use crate::quantum::QuantumError;

/// The Pauli generator P of a gate exp(−iθP/2), if the gate has an angle.
pub(crate) fn generator(g: &Gate) -> Option<PauliString> {
    match *g {
        Gate::Rot { axis, q, .. } => Some(match axis {
            Axis::X => PauliString { x: 1 << q, z: 0 },
            Axis::Y => PauliString {
                x: 1 << q,
                z: 1 << q,
            },
            Axis::Z => PauliString { x: 0, z: 1 << q },
        }),
        Gate::Rzz(a, b, _) => Some(PauliString {
            x: 0,
            z: (1 << a) | (1 << b),
        }),
        _ => None,
    }
}

/// **h**, ∂L/∂params and ∂L/∂inputs of one sample with cotangent `cot` (= ∂L/∂h).
pub fn vjp_one(c: &Circuit, params: &[f64], inputs: &[f64], cot: &[f64]) -> Vjp {
    let mut psi = simulate(c, params, inputs, None);
    let h: Vec<f64> = c
        .observables()
        .iter()
        .map(|o| o.expectation(&psi))
        .collect();
    // λ = O_c ψ with O_c = Σ_k cot_k O_k.
    let mut lam = vec![C64::new(0.0, 0.0); psi.len()];
    for (ck, o) in cot.iter().zip(c.observables()) {
        for (coef, p) in &o.terms {
            p.apply_add(ck * coef, &psi, &mut lam);
        }
    }
    let mut r = Vjp {
        out: h,
        dparams: vec![0.0; c.num_params()],
        dinputs: vec![0.0; c.num_inputs()],
    };
    let mut p_psi = vec![C64::new(0.0, 0.0); psi.len()];
    for g in c.primitives().iter().rev() {
        let theta = g.angle().map_or(0.0, |a| a.value(params, inputs));
        // ψ and λ are in the frame right after g: ∂L/∂θ = Im⟨λ|P|ψ⟩.
        if let (Some(p), Some(angle)) = (generator(g), g.angle()) {
            p_psi.fill(C64::new(0.0, 0.0));
            p.apply_add(1.0, &psi, &mut p_psi);
            let d: f64 = lam.iter().zip(&p_psi).map(|(l, v)| (l.conj() * v).im).sum();
            angle.accumulate(d, params, inputs, &mut r.dparams, &mut r.dinputs);
        }
        // Undo g (`state::inverse`).
        let (gi, ti) = inverse(g, theta);
        apply_gate(&mut psi, &gi, ti);
        apply_gate(&mut lam, &gi, ti);
    }
    r
}

/// [`vjp_one`] over a batch (same contract as [`crate::quantum::batch::vjp`]).
pub fn vjp(
    c: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
    cot: &[f64],
) -> Result<Vjp, QuantumError> {
    c.check_call(inputs, params)?;
    let (ni, k) = (c.num_inputs(), c.num_outputs());
    let mut r = Vjp::zeros(c, batch);
    for i in 0..batch {
        let one = vjp_one(
            c,
            params,
            &inputs[i * ni..(i + 1) * ni],
            &cot[i * k..(i + 1) * k],
        );
        r.out[i * k..(i + 1) * k].copy_from_slice(&one.out);
        r.dinputs[i * ni..(i + 1) * ni].copy_from_slice(&one.dinputs);
        r.dparams
            .iter_mut()
            .zip(&one.dparams)
            .for_each(|(d, v)| *d += v);
    }
    Ok(r)
}
