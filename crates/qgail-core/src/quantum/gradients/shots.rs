//! Finite-shot estimates: each expectation is estimated from `shots` seeded projective
//! measurements per sample, as on hardware. Pauli terms are grouped greedily into
//! qubit-wise commuting sets; each set is measured `shots` times after rotating X-factors
//! with H and Y-factors with H·S†. The parameter-shift gradient (eq 21) is estimated the
//! same way, every shifted circuit with its own shots. The estimate of one Pauli string P
//! has variance (1 − ⟨P⟩²)/shots.
//!
//! Seeding: run r of sample i (r = 0 unshifted, 2g+1 / 2g+2 for gate g shifted by ±π/2)
//! draws from `crate::rng::stream(seed, i·(2G+1) + r)`, G = number of gates, so results do
//! not depend on the thread count or on the order of evaluation.

use num_complex::Complex64 as C64;
use rand::Rng as _;
use rayon::prelude::*;

use crate::quantum::batch::Vjp;
use crate::quantum::circuit::Circuit;
use crate::quantum::gates::{apply_1q, hadamard, M2};
use crate::quantum::observable::PauliString;
use crate::quantum::reference::state::simulate;
use crate::quantum::QuantumError;

/// Groups of qubit-wise commuting terms: per group the measurement letter of each qubit
/// and the (observable, coefficient, string) terms it serves.
/// A measurement basis (one letter per qubit) and the (observable, coefficient, string) terms it serves.
pub(crate) type Group = (Vec<char>, Vec<(usize, f64, PauliString)>);

pub(crate) fn groups(c: &Circuit) -> Vec<Group> {
    let n = c.num_qubits();
    let mut gs: Vec<Group> = Vec::new();
    for (k, o) in c.observables().iter().enumerate() {
        for &(coef, p) in &o.terms {
            let fits = |basis: &Vec<char>| {
                (0..n).all(|q| p.letter(q) == 'I' || basis[q] == 'I' || basis[q] == p.letter(q))
            };
            let gi = match gs.iter().position(|(b, _)| fits(b)) {
                Some(gi) => gi,
                None => {
                    gs.push((vec!['I'; n], Vec::new()));
                    gs.len() - 1
                }
            };
            let (basis, terms) = &mut gs[gi];
            for (q, b) in basis.iter_mut().enumerate() {
                if p.letter(q) != 'I' {
                    *b = p.letter(q);
                }
            }
            terms.push((k, coef, p));
        }
    }
    gs
}

/// Shot estimate of **h** for one state.
pub fn estimate(c: &Circuit, psi: &[C64], shots: u64, rng: &mut crate::rng::Rng) -> Vec<f64> {
    let mut h = vec![0.0; c.num_outputs()];
    let s_dag: M2 = [
        C64::new(1.0, 0.0),
        C64::new(0.0, 0.0),
        C64::new(0.0, 0.0),
        C64::new(0.0, -1.0),
    ];
    for (basis, terms) in groups(c) {
        let mut phi = psi.to_vec();
        for (q, b) in basis.iter().enumerate() {
            match b {
                'X' => apply_1q(&mut phi, q, &hadamard()),
                'Y' => {
                    apply_1q(&mut phi, q, &s_dag);
                    apply_1q(&mut phi, q, &hadamard())
                }
                _ => {}
            }
        }
        let mut cdf = Vec::with_capacity(phi.len());
        let mut acc = 0.0;
        for a in &phi {
            acc += a.norm_sqr();
            cdf.push(acc);
        }
        let mut sums = vec![0i64; terms.len()];
        for _ in 0..shots {
            let u: f64 = rng.random::<f64>() * acc;
            let x = cdf.partition_point(|&v| v <= u).min(phi.len() - 1);
            for (t, (_, _, p)) in terms.iter().enumerate() {
                let support = p.x | p.z;
                sums[t] += if (x & support).count_ones() % 2 == 0 {
                    1
                } else {
                    -1
                };
            }
        }
        for ((k, coef, _), s) in terms.iter().zip(sums) {
            h[*k] += coef * s as f64 / shots as f64;
        }
    }
    h
}

fn run_index(c: &Circuit, i: usize, shift: Option<(usize, f64)>) -> u64 {
    let r = match shift {
        None => 0,
        Some((g, d)) => 2 * g + if d > 0.0 { 1 } else { 2 },
    };
    (i * (2 * c.primitives().len() + 1) + r) as u64
}

/// Most shots per expectation: each shot is drawn one by one, so 10⁸ already takes seconds
/// per expectation and sample, with a standard error below 10⁻⁴.
pub const MAX_SHOTS: u64 = 100_000_000;

/// Check a shot count: at least 1, at most [`MAX_SHOTS`].
pub fn check_shots(shots: u64) -> Result<(), QuantumError> {
    if shots == 0 {
        return Err(QuantumError::Invalid("shots must be at least 1".into()));
    }
    if shots > MAX_SHOTS {
        return Err(QuantumError::Invalid(format!(
            "shots = {shots} is above the limit of {MAX_SHOTS} shots per expectation (standard error already below 1e-4); average runs with different seeds for more, or use the exact `adjoint` method"
        )));
    }
    Ok(())
}

/// Shot estimate of one (possibly shifted) run of sample `i`.
pub fn eval(
    c: &Circuit,
    params: &[f64],
    x: &[f64],
    i: usize,
    shift: Option<(usize, f64)>,
    shots: u64,
    seed: u64,
) -> Vec<f64> {
    let psi = simulate(c, params, x, shift);
    let mut rng = crate::rng::stream(seed, run_index(c, i, shift));
    estimate(c, &psi, shots, &mut rng)
}

/// Shot-estimated **h** for a batch.
#[allow(clippy::too_many_arguments)]
pub fn forward(
    c: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
    shots: u64,
    seed: u64,
    out: &mut [f64],
) -> Result<(), QuantumError> {
    check_shots(shots)?;
    let b = c.check_call(inputs, params)?;
    let (ni, k) = (c.num_inputs(), c.num_outputs());
    if ni > 0 && b != batch {
        return Err(QuantumError::InputShape {
            n_inputs: ni,
            len: inputs.len(),
        });
    }
    out.par_chunks_mut(k).enumerate().for_each(|(i, h)| {
        h.copy_from_slice(&eval(
            c,
            params,
            &inputs[i * ni..(i + 1) * ni],
            i,
            None,
            shots,
            seed,
        ));
    });
    Ok(())
}

/// Shot-estimated parameter-shift VJP (same contract as [`crate::quantum::batch::vjp`]).
pub fn vjp(
    c: &Circuit,
    params: &[f64],
    inputs: &[f64],
    batch: usize,
    cot: &[f64],
    shots: u64,
    seed: u64,
) -> Result<Vjp, QuantumError> {
    check_shots(shots)?;
    let f = |i: usize, p: &[f64], x: &[f64], sh: Option<(usize, f64)>| {
        eval(c, p, x, i, sh, shots, seed)
    };
    super::shift::vjp_with(c, params, inputs, batch, cot, &f)
}
