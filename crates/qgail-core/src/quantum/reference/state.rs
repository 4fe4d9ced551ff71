//! A plain gate-by-gate state-vector simulator, independent of the fused batch kernels.
//! It is the reference for tests and the engine of the parameter-shift rule and of shots
//! (each gate's angle can be offset, see [`simulate`]).

use num_complex::Complex64 as C64;

use crate::quantum::circuit::Circuit;
use crate::quantum::gates::{apply_1q, hadamard, pauli_x, rot, Gate};

/// Apply one gate with angle `theta` (ignored for fixed gates).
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
    for (i, g) in circuit.gates().iter().enumerate() {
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

/// **h** for one sample, by the reference simulator.
pub fn expectations(circuit: &Circuit, params: &[f64], inputs: &[f64]) -> Vec<f64> {
    let psi = simulate(circuit, params, inputs, None);
    circuit
        .observables()
        .iter()
        .map(|o| o.expectation(&psi))
        .collect()
}

/// ‖ψ‖².
pub fn norm_sqr(psi: &[C64]) -> f64 {
    psi.iter().map(|a| a.norm_sqr()).sum()
}
