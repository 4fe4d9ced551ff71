//! Monte-Carlo trajectories: pure states whose average over random Kraus outcomes is the
//! density matrix of [`super::density`] (`notes.md`: the unravelling and its error).
//!
//! After every gate, with probability p the depolarizing channel applies one of the d²
//! Pauli strings on the gate's qubits, uniformly (I included); amplitude damping then
//! jumps (|1⟩ → |0⟩) with probability γ·P(qubit = 1) or applies the no-jump operator
//! K₀ = diag(1, √(1−γ)), renormalised.
//!
//! Seeding: trajectories of row i run in chunks of [`CHUNK`]; chunk j of row i draws from
//! `crate::rng::stream(seed, i·chunks + j)`, chunks are summed in order, so results do not
//! depend on the thread count.

use num_complex::Complex64 as C64;
use rand::Rng as _;
use rayon::prelude::*;

use super::sample::{basis_gates, cdf, draw_shot, readout_factor};
use super::stats::Stats;
use super::{Estimate, Job, NoiseError, NoiseModel};
use crate::quantum::gates::{apply_1q, pauli_x, Gate, M2};
use crate::quantum::state::apply_gate;

/// Trajectories per rayon task (and per random stream).
pub const CHUNK: u64 = 64;

fn pauli(letter: usize) -> Option<M2> {
    let (o, z, i) = (C64::new(1.0, 0.0), C64::new(0.0, 0.0), C64::new(0.0, 1.0));
    match letter {
        1 => Some(pauli_x()),
        2 => Some([z, -i, i, z]),
        3 => Some([o, z, z, -o]),
        _ => None,
    }
}

/// With probability `p`, a uniformly drawn Pauli string on `qubits`.
fn depolarizing_kick(psi: &mut [C64], qubits: &[usize], p: f64, rng: &mut crate::rng::Rng) {
    if p == 0.0 || rng.random::<f64>() >= p {
        return;
    }
    let idx: usize = rng.random_range(0..1usize << (2 * qubits.len()));
    for (j, &q) in qubits.iter().enumerate() {
        if let Some(m) = pauli((idx >> (2 * j)) & 3) {
            apply_1q(psi, q, &m);
        }
    }
}

/// One amplitude-damping Kraus outcome on qubit `q`, drawn with probability ‖K_k ψ‖².
fn damping_jump(psi: &mut [C64], q: usize, g: f64, rng: &mut crate::rng::Rng) {
    if g == 0.0 {
        return;
    }
    let b = 1usize << q;
    let p1: f64 = (0..psi.len())
        .filter(|x| x & b != 0)
        .map(|x| psi[x].norm_sqr())
        .sum();
    if rng.random::<f64>() < g * p1 {
        let s = 1.0 / p1.sqrt();
        for x in (0..psi.len()).filter(|x| x & b != 0) {
            psi[x ^ b] = psi[x] * s;
            psi[x] = C64::new(0.0, 0.0);
        }
    } else {
        let s0 = 1.0 / (1.0 - g * p1).sqrt();
        let s1 = (1.0 - g).sqrt() * s0;
        for (x, v) in psi.iter_mut().enumerate() {
            *v *= if x & b != 0 { s1 } else { s0 };
        }
    }
}

/// Run one trajectory of the bound gate list from |0…0⟩ into `psi`.
pub fn trajectory(
    gates: &[(Gate, f64)],
    model: &NoiseModel,
    rng: &mut crate::rng::Rng,
    psi: &mut [C64],
) {
    psi.fill(C64::new(0.0, 0.0));
    psi[0] = C64::new(1.0, 0.0);
    for (g, theta) in gates {
        apply_gate(psi, g, *theta);
        if model.gates_are_ideal() {
            continue;
        }
        let qs = g.qubits();
        depolarizing_kick(psi, &qs, model.depolarizing().for_arity(qs.len()), rng);
        let gamma = model.damping().for_arity(qs.len());
        for &q in &qs {
            damping_jump(psi, q, gamma, rng);
        }
    }
}

/// Shots drawn from trajectory `t` of `t_eff` when `shots` are spread over them.
fn shots_of(t: u64, t_eff: u64, shots: u64) -> u64 {
    shots / t_eff + u64::from(t < shots % t_eff)
}

/// [`super::estimate`] by trajectories: (row, chunk) tasks in parallel.
pub(crate) fn run(job: &Job, count: u64) -> Result<Estimate, NoiseError> {
    let (c, model, sim, batch) = (job.c, job.model, job.sim, job.batch);
    let (n, k) = (c.num_qubits(), c.num_outputs());
    let t_eff = sim.shots().map_or(count, |s| count.min(s));
    let chunks = t_eff.div_ceil(CHUNK);
    let groups = crate::quantum::shots::groups(c);
    let partial: Vec<Stats> = (0..batch as u64 * chunks)
        .into_par_iter()
        .map(|j| {
            let (i, ch) = (j / chunks, j % chunks);
            let gates = job.gates(i as usize);
            let mut rng = crate::rng::stream(sim.seed(), j);
            let mut psi = vec![C64::new(0.0, 0.0); 1 << n];
            let (mut phi, mut cdfs) = (Vec::new(), vec![Vec::new(); groups.len()]);
            let (mut stats, mut z) = (Stats::new(k), vec![0.0; k]);
            for t in ch * CHUNK..((ch + 1) * CHUNK).min(t_eff) {
                trajectory(&gates, model, &mut rng, &mut psi);
                z.fill(0.0);
                let Some(shots) = sim.shots() else {
                    for (zk, o) in z.iter_mut().zip(c.observables()) {
                        *zk = o
                            .terms
                            .iter()
                            .map(|(coef, p)| {
                                coef * readout_factor(model.readout(), p) * p.expectation(&psi)
                            })
                            .sum();
                    }
                    stats.add_cluster(&z, 1);
                    continue;
                };
                for ((basis, _), out) in groups.iter().zip(&mut cdfs) {
                    phi.clone_from(&psi);
                    for (g, theta) in basis_gates(basis) {
                        apply_gate(&mut phi, &g, theta);
                    }
                    cdf(phi.iter().map(|a| a.norm_sqr()), out);
                }
                let m = shots_of(t, t_eff, shots);
                for _ in 0..m {
                    draw_shot(&groups, &cdfs, model.readout(), &mut rng, &mut z);
                }
                stats.add_cluster(&z, m);
            }
            stats
        })
        .collect();
    let (mut values, mut std_err) = (vec![0.0; batch * k], vec![0.0; batch * k]);
    for (i, per_row) in partial.chunks(chunks as usize).enumerate() {
        let mut total = Stats::new(k);
        per_row.iter().for_each(|s| total.merge(s));
        total.finish(
            &mut values[i * k..(i + 1) * k],
            &mut std_err[i * k..(i + 1) * k],
        );
    }
    Ok(Estimate { values, std_err })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shots_spread_over_trajectories_add_up() {
        for (t_eff, shots) in [(3, 10), (5, 5), (7, 100)] {
            let total: u64 = (0..t_eff).map(|t| shots_of(t, t_eff, shots)).sum();
            assert_eq!(total, shots);
        }
    }

    #[test]
    fn damping_jumps_keep_the_state_normalised() {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let mut rng = crate::rng::rng(1);
        for _ in 0..50 {
            let mut psi = vec![C64::new(h, 0.0), C64::new(0.0, h)];
            damping_jump(&mut psi, 0, 0.6, &mut rng);
            let norm: f64 = psi.iter().map(|a| a.norm_sqr()).sum();
            assert!((norm - 1.0).abs() < 1e-15);
        }
    }
}
