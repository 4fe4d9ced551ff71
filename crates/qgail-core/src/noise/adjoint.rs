//! The exact gradient of noisy expectations: the vector–Jacobian product of
//! h_k = Tr(O_k ρ(θ, x)) (readout included) with respect to the circuit parameters and the
//! inputs, by an adjoint sweep on the density matrix — the simulator's shortcut for what a
//! device would estimate by the parameter-shift rule ([`super::shift`]).
//!
//! The forward pass keeps σ_j = U_j ρ_{j−1} U_j† (the state right after gate j, before its
//! channels) for every gate with a differentiable angle; the backward pass carries the
//! Heisenberg-picture observable Λ from O_c = Σ_k c_k O_k back through the adjoint channels
//! and gates and reads ∂L/∂θ_j = Im Tr(Λ'_j P_j σ_j) (derivation: `gradient.md`). The sweep
//! is written out gate by gate on the density-matrix kernels of [`super::density`] and
//! [`super::channels`]; it is its own reference (no fused kernel stands beside it).
//!
//! Memory: one density matrix per differentiable gate and row (16·4ⁿ bytes each), checked
//! before it is allocated.

use num_complex::Complex64 as C64;
use rayon::prelude::*;

use super::channels::{damp_adjoint, depolarize};
use super::density::{alloc, apply_gate_dm, apply_noise_dm, check_size, density_bytes, observe};
use super::sample::readout_factor;
use super::{bound_gates, NoiseError, NoiseModel};
use crate::quantum::batch::Vjp;
use crate::quantum::gates::{Angle, Gate};
use crate::quantum::observable::PauliString;
use crate::quantum::reference::adjoint_ref::generator;
use crate::quantum::{Circuit, QuantumError};

/// Most bytes of kept states per row (the forward pass's σ_j): 4 GiB.
pub const MAX_KEPT_BYTES: u128 = 4 << 30;

/// Λ = Σ_k c_k Σ_t coef_t (1 − 2r)^|supp P_t| P_t as a dense matrix: the observable whose
/// plain expectation is the read-out loss Σ_k c_k h_k.
fn cotangent_observable(c: &Circuit, cot: &[f64], r: f64) -> Result<Vec<C64>, NoiseError> {
    let n = c.num_qubits();
    let dim = 1usize << n;
    let mut lam = alloc(n)?;
    for (ck, o) in cot.iter().zip(c.observables()) {
        for (coef, p) in &o.terms {
            let w = ck * coef * readout_factor(r, p);
            // ⟨x ⊕ f|P|x⟩ = phase(x).
            for x in 0..dim {
                lam[(x ^ p.x) * dim + x] += p.phase(x) * w;
            }
        }
    }
    Ok(lam)
}

/// Tr(Λ P σ) = Σ_{a,b} Λ[a][b] ⟨b|P σ|a⟩, with ⟨b|P σ|a⟩ = phase(b ⊕ f) σ[b ⊕ f][a].
fn trace_lam_p_sigma(lam: &[C64], p: &PauliString, sigma: &[C64], dim: usize) -> C64 {
    let mut t = C64::new(0.0, 0.0);
    for b in 0..dim {
        let src = b ^ p.x;
        let ph = p.phase(src);
        for a in 0..dim {
            t += lam[a * dim + b] * ph * sigma[src * dim + a];
        }
    }
    t
}

/// The adjoint of the gate's channels on Λ: damping on each of its qubits (last first),
/// then the depolarizing channel, which is its own adjoint.
fn noise_adjoint(lam: &mut [C64], n: usize, g: &Gate, model: &NoiseModel) {
    let qs = g.qubits();
    let gamma = model.damping().for_arity(qs.len());
    for &q in qs.iter().rev() {
        damp_adjoint(lam, n, q, gamma);
    }
    depolarize(lam, n, &qs, model.depolarizing().for_arity(qs.len()));
}

fn differentiable(g: &Gate) -> bool {
    g.angle().is_some_and(|a| !matches!(a, Angle::Const(_)))
}

/// Refuse a row whose kept states would not fit [`MAX_KEPT_BYTES`].
fn check_kept(c: &Circuit) -> Result<usize, NoiseError> {
    let n = c.num_qubits();
    check_size(n)?;
    let kept = c.primitives().iter().filter(|g| differentiable(g)).count();
    let need = density_bytes(n) * kept as u128;
    if need > MAX_KEPT_BYTES {
        return Err(NoiseError::Invalid(format!(
            "the exact noisy gradient keeps one density matrix per differentiable gate: {kept} gates on {n} qubits need {} per row, above {} (use the parameter-shift method)",
            crate::quantum::circuit::human_bytes(need),
            crate::quantum::circuit::human_bytes(MAX_KEPT_BYTES)
        )));
    }
    Ok(kept)
}

/// **h**, ∂L/∂params and ∂L/∂inputs of one row `x` with cotangent `cot` (= ∂L/∂h).
pub fn vjp_one(
    c: &Circuit,
    params: &[f64],
    x: &[f64],
    model: &NoiseModel,
    cot: &[f64],
) -> Result<Vjp, NoiseError> {
    let kept_count = check_kept(c)?;
    let n = c.num_qubits();
    let dim = 1usize << n;
    let gates = bound_gates(c, params, x);
    // Forward: ρ_j = E_j(U_j ρ_{j−1} U_j†), keeping σ_j = U_j ρ_{j−1} U_j†.
    let mut rho = alloc(n)?;
    rho[0] = C64::new(1.0, 0.0);
    let mut kept: Vec<Vec<C64>> = Vec::with_capacity(kept_count);
    for (g, theta) in &gates {
        apply_gate_dm(&mut rho, n, g, *theta);
        if differentiable(g) {
            let mut s = Vec::new();
            s.try_reserve_exact(rho.len())
                .map_err(|_| NoiseError::OutOfMemory {
                    n,
                    need: crate::quantum::circuit::human_bytes(density_bytes(n)),
                })?;
            s.extend_from_slice(&rho);
            kept.push(s);
        }
        if !model.gates_are_ideal() {
            apply_noise_dm(&mut rho, n, g, model);
        }
    }
    let mut r = Vjp {
        out: vec![0.0; c.num_outputs()],
        dparams: vec![0.0; c.num_params()],
        dinputs: vec![0.0; c.num_inputs()],
    };
    observe(c, &rho, model.readout(), &mut r.out);
    drop(rho);
    // Backward: Λ_N = O_c; Λ'_j = E_j†(Λ_j); ∂L/∂θ_j = Im Tr(Λ'_j P_j σ_j);
    // Λ_{j−1} = U_j† Λ'_j U_j.
    let mut lam = cotangent_observable(c, cot, model.readout())?;
    for (g, theta) in gates.iter().rev() {
        if !model.gates_are_ideal() {
            noise_adjoint(&mut lam, n, g, model);
        }
        if differentiable(g) {
            let sigma = kept.pop().expect("one kept state per differentiable gate");
            let p = generator(g).expect("a differentiable gate has a generator");
            let d = trace_lam_p_sigma(&lam, &p, &sigma, dim).im;
            let a = g.angle().expect("differentiable gate");
            a.accumulate(d, params, x, &mut r.dparams, &mut r.dinputs);
        }
        // U† (`state::inverse`): U(−θ) for the rotations, m† for a unitary.
        let (gi, ti) = crate::quantum::state::inverse(g, *theta);
        apply_gate_dm(&mut lam, n, &gi, ti);
    }
    Ok(r)
}

/// The exact noisy VJP of a batch (the contract of [`crate::quantum::batch::vjp`]): rows in
/// parallel, their parameter gradients summed in row order, so the result does not depend
/// on the thread count.
pub fn vjp(
    c: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
    cot: &[f64],
    model: &NoiseModel,
) -> Result<Vjp, NoiseError> {
    let (ni, k) = (c.num_inputs(), c.num_outputs());
    check_batch(c, params, inputs, batch, cot)?;
    check_kept(c)?;
    let rows: Result<Vec<Vjp>, NoiseError> = (0..batch)
        .into_par_iter()
        .map(|i| {
            vjp_one(
                c,
                params,
                &inputs[i * ni..(i + 1) * ni],
                model,
                &cot[i * k..(i + 1) * k],
            )
        })
        .collect();
    let mut r = Vjp::zeros(c, batch);
    for (i, one) in rows?.into_iter().enumerate() {
        r.out[i * k..(i + 1) * k].copy_from_slice(&one.out);
        r.dinputs[i * ni..(i + 1) * ni].copy_from_slice(&one.dinputs);
        r.dparams
            .iter_mut()
            .zip(&one.dparams)
            .for_each(|(d, v)| *d += v);
    }
    Ok(r)
}

/// The shape checks of a batched VJP: parameters, `[batch, n_inputs]` inputs and a finite
/// `[batch, K]` cotangent.
pub(crate) fn check_batch(
    c: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
    cot: &[f64],
) -> Result<(), NoiseError> {
    let b = c.check_call(inputs, params)?;
    let (ni, k) = (c.num_inputs(), c.num_outputs());
    if ni > 0 && b != batch {
        return Err(QuantumError::InputShape {
            n_inputs: ni,
            len: inputs.len(),
        }
        .into());
    }
    if cot.len() != batch * k {
        return Err(QuantumError::Invalid(format!(
            "cotangent: expected {batch} × {k} values, got {}",
            cot.len()
        ))
        .into());
    }
    if let Some(i) = cot.iter().position(|v| !v.is_finite()) {
        return Err(QuantumError::NonFinite {
            what: format!("cotangent {i}"),
        }
        .into());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantum::{Axis, Observable};

    #[test]
    fn damped_rotation_has_the_closed_form_derivative() {
        // RY(θ)|0⟩ then amplitude damping γ: ⟨Z⟩ = 1 − 2(1 − γ) sin²(θ/2),
        // d⟨Z⟩/dθ = −(1 − γ) sin θ; ⟨X⟩ = √(1−γ) sin θ, d⟨X⟩/dθ = √(1−γ) cos θ.
        let (theta, g) = (0.9f64, 0.3);
        let gate = Gate::Rot {
            axis: Axis::Y,
            q: 0,
            angle: Angle::Param(0),
        };
        let obs = vec![
            Observable::parse("Z0", 1).unwrap(),
            Observable::parse("X0", 1).unwrap(),
        ];
        let c = Circuit::from_gates(1, 0, 1, vec![gate], obs, vec![]).unwrap();
        let m = NoiseModel::parse(&format!("amplitude-damping:{g}")).unwrap();
        let dz = vjp(&c, &[theta], &[], 1, &[1.0, 0.0], &m).unwrap();
        let dx = vjp(&c, &[theta], &[], 1, &[0.0, 1.0], &m).unwrap();
        assert!((dz.dparams[0] + (1.0 - g) * theta.sin()).abs() < 1e-14);
        assert!((dx.dparams[0] - (1.0 - g).sqrt() * theta.cos()).abs() < 1e-14);
        let want_z = 1.0 - 2.0 * (1.0 - g) * (theta / 2.0).sin().powi(2);
        assert!((dz.out[0] - want_z).abs() < 1e-14);
    }

    #[test]
    fn without_noise_it_is_the_state_vector_adjoint() {
        let c = crate::quantum::AnsatzConfig::new(3, 2, "Z0 Z1 + 0.5*X2")
            .build()
            .unwrap();
        let p = c.init_params(4);
        let x = [0.3, -0.7, 1.1, 0.2, 0.5, -0.4];
        let cot = [0.7, -1.2];
        let dm = vjp(&c, &p, &x, 2, &cot, &NoiseModel::ideal()).unwrap();
        let sv = crate::quantum::adjoint_ref::vjp(&c, &p, &x, 2, &cot).unwrap();
        for (a, b) in dm
            .dparams
            .iter()
            .chain(&dm.dinputs)
            .chain(&dm.out)
            .zip(sv.dparams.iter().chain(&sv.dinputs).chain(&sv.out))
        {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    fn kept_states_are_bounded_before_allocating() {
        let gates: Vec<Gate> = (0..400)
            .map(|i| Gate::Rot {
                axis: Axis::X,
                q: i % 10,
                angle: Angle::Param(0),
            })
            .collect();
        let obs = vec![Observable::parse("Z0", 10).unwrap()];
        let c = Circuit::from_gates(10, 0, 1, gates, obs, vec![]).unwrap();
        let e = vjp(&c, &[0.1], &[], 1, &[1.0], &NoiseModel::ideal()).unwrap_err();
        assert!(e.to_string().contains("parameter-shift"), "{e}");
    }
}
