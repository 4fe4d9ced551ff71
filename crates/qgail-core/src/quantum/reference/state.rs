//! A plain state-vector simulator over a circuit's primitives, gate by gate, independent
//! of the fused batch kernels. It is the reference for tests and the engine of the
//! parameter-shift rule and of shots (each gate's angle can be offset, see [`simulate`]);
//! [`states`] runs the textbook simulator ([`super::textbook`]) on a batch, for front ends
//! that need the state itself (probabilities, samples).
//!
//! Basis order: amplitude `x` is the basis state whose qubit q is bit q of x (qubit 0 is the
//! least significant bit).

use num_complex::Complex64 as C64;

use rayon::prelude::*;

use crate::quantum::circuit::Circuit;
use crate::quantum::gates::{apply_1q, hadamard, pauli_x, rot, Gate};
use crate::quantum::unitary::{apply_2q, dagger4};
use crate::quantum::QuantumError;

/// Apply one primitive gate ([`Gate::is_primitive`], the gates of
/// [`Circuit::primitives`]) with angle `theta` (ignored for fixed gates).
pub fn apply_gate(psi: &mut [C64], g: &Gate, theta: f64) {
    let (c, s) = ((theta / 2.0).cos(), (theta / 2.0).sin());
    match *g {
        Gate::Rot { axis, q, .. } => apply_1q(psi, q, &rot(axis, c, s)),
        Gate::H(q) => apply_1q(psi, q, &hadamard()),
        Gate::X(q) => apply_1q(psi, q, &pauli_x()),
        Gate::Cz(a, b) => {
            let m = (1 << a) | (1 << b);
            for (x, v) in psi.iter_mut().enumerate() {
                if x & m == m {
                    *v = -*v;
                }
            }
        }
        Gate::Cnot(ctl, t) => {
            for x in 0..psi.len() {
                if (x >> ctl) & 1 == 1 && (x >> t) & 1 == 0 {
                    psi.swap(x, x | (1 << t));
                }
            }
        }
        Gate::Rzz(a, b, _) => {
            // exp(−iθ/2 z_a z_b): phase e^{−iθ/2} when the bits agree, e^{+iθ/2} otherwise.
            let (same, diff) = (C64::new(c, -s), C64::new(c, s));
            for (x, v) in psi.iter_mut().enumerate() {
                let agree = ((x >> a) ^ (x >> b)) & 1 == 0;
                *v *= if agree { same } else { diff };
            }
        }
        Gate::Unitary2 { a, b, ref m } => apply_2q(psi, a, b, m),
        _ => unreachable!(
            "{} is lowered onto primitives before it is simulated",
            g.name()
        ),
    }
}

/// The gate and angle that undo a primitive gate with angle `theta`: the rotations by
/// −θ, a unitary by its conjugate transpose; H, X, CZ and CNOT are their own inverses.
pub fn inverse(g: &Gate, theta: f64) -> (Gate, f64) {
    match *g {
        Gate::Unitary2 { a, b, ref m } => (
            Gate::Unitary2 {
                a,
                b,
                m: dagger4(m),
            },
            0.0,
        ),
        _ => (*g, -theta),
    }
}

/// Final state for one sample. `shift = Some((gate, δ))` adds δ to that gate's angle
/// (the parameter-shift rule's ±π/2).
pub fn simulate(
    circuit: &Circuit,
    params: &[f64],
    inputs: &[f64],
    shift: Option<(usize, f64)>,
) -> Vec<C64> {
    let mut psi = vec![C64::new(0.0, 0.0); 1 << circuit.num_qubits()];
    psi[0] = C64::new(1.0, 0.0);
    for (i, g) in circuit.primitives().iter().enumerate() {
        let mut theta = g.angle().map_or(0.0, |a| a.value(params, inputs));
        if let Some((j, d)) = shift {
            if i == j {
                theta += d;
            }
        }
        apply_gate(&mut psi, g, theta);
    }
    psi
}

/// **h** for one sample, by the textbook simulator ([`super::textbook`]: the gates as
/// built, each as its dense matrix), the oracle of every kernel's test.
pub fn expectations(circuit: &Circuit, params: &[f64], inputs: &[f64]) -> Vec<f64> {
    let psi = super::textbook::simulate(circuit, params, inputs);
    circuit
        .observables()
        .iter()
        .map(|o| o.expectation(&psi))
        .collect()
}

/// The final state of every row of `inputs` (`[batch, n_inputs]`), `[batch, 2^n]` row-major,
/// by the textbook simulator (the gates as built, so with their exact global phases);
/// rows run in parallel (no randomness: the result does not depend on the thread count).
/// The whole output is checked against the allocation budget before anything is allocated.
pub fn states(
    circuit: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
) -> Result<Vec<C64>, QuantumError> {
    let b = circuit.check_call(inputs, params)?;
    let ni = circuit.num_inputs();
    if ni > 0 && b != batch {
        return Err(QuantumError::InputShape {
            n_inputs: ni,
            len: inputs.len(),
        });
    }
    let dim = 1usize << circuit.num_qubits();
    crate::limits::check_alloc("states (batch × 2^qubits)", batch as f64 * dim as f64, 16)
        .map_err(|e| QuantumError::Invalid(e.to_string()))?;
    let mut out = vec![C64::new(0.0, 0.0); batch * dim];
    out.par_chunks_mut(dim).enumerate().for_each(|(i, psi)| {
        let x = if ni > 0 {
            &inputs[i * ni..(i + 1) * ni]
        } else {
            &[][..]
        };
        psi.copy_from_slice(&super::textbook::simulate(circuit, params, x));
    });
    Ok(out)
}

/// ‖ψ‖².
pub fn norm_sqr(psi: &[C64]) -> f64 {
    psi.iter().map(|a| a.norm_sqr()).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantum::{AnsatzConfig, Observable};

    /// Basis order: H on qubit 0 of two qubits puts weight on x = 0 and x = 1 (bit 0).
    #[test]
    fn qubit_zero_is_the_least_significant_bit() {
        let obs = vec![Observable::parse("Z0", 2).unwrap()];
        let c = Circuit::from_gates(2, 0, 0, vec![Gate::H(0)], obs, vec![]).unwrap();
        let psi = states(&c, &[], &[], 1).unwrap();
        let r = std::f64::consts::FRAC_1_SQRT_2;
        let want = [r, r, 0.0, 0.0];
        for (a, w) in psi.iter().zip(want) {
            assert!((a.re - w).abs() < 1e-15 && a.im == 0.0, "{psi:?}");
        }
    }

    /// Every row is that row's textbook state, and its expectations are the fast kernels'.
    #[test]
    fn batch_states_are_the_rows_states() {
        let c = AnsatzConfig::new(3, 2, "ZZZ").build().unwrap();
        let mut r = crate::rng::rng(3);
        use rand::Rng as _;
        let params: Vec<f64> = (0..c.num_params())
            .map(|_| r.random_range(-3.0..3.0))
            .collect();
        let batch = 37;
        let inputs: Vec<f64> = (0..batch * c.num_inputs())
            .map(|_| r.random_range(-2.0..2.0))
            .collect();
        let psi = states(&c, &params, &inputs, batch).unwrap();
        let mut h = vec![0.0; batch * c.num_outputs()];
        crate::quantum::batch::forward(&c, &params, &inputs, batch, &mut h).unwrap();
        let (dim, ni) = (1 << c.num_qubits(), c.num_inputs());
        for i in 0..batch {
            let row = &psi[i * dim..(i + 1) * dim];
            let x = &inputs[i * ni..(i + 1) * ni];
            assert_eq!(row, &super::super::textbook::simulate(&c, &params, x)[..]);
            let e = c.observables()[0].expectation(row);
            assert!((e - h[i]).abs() < 1e-12, "row {i}: {e} vs {}", h[i]);
        }
        assert!(states(&c, &params, &inputs[1..], batch).is_err());
    }
}
