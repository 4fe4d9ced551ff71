//! Exact density-matrix simulation: ρ ↦ U ρ U† for every gate, then the gate's channels.
//!
//! ρ is stored as one vector over 2n bits (`channels` module docs): U acts on the row
//! bits n..2n and Ū on the column bits 0..n, so every gate is two state-vector gate
//! applications by [`crate::quantum::state::apply_gate`]: the gate moved up by n qubits,
//! then its complex conjugate (RX(θ)‾ = RX(−θ), RZ(θ)‾ = RZ(−θ), RZZ(θ)‾ = RZZ(−θ); RY, H,
//! X, CZ and CNOT are real; a unitary's conjugate is its entries' conjugates). It runs the
//! circuit's primitives ([`Circuit::primitives`]), so a named gate such as CRX gets the
//! channels of each primitive it is lowered onto, as it did when PennyLane decomposed it.

use num_complex::Complex64 as C64;
use rayon::prelude::*;

use super::channels::{damp, depolarize};
use super::sample::{basis_gates, cdf, draw_shot, readout_factor};
use super::stats::Stats;
use super::{bound_gates, Estimate, Job, NoiseError, NoiseModel};
use crate::quantum::gates::{Axis, Gate};
use crate::quantum::observable::PauliString;
use crate::quantum::state::apply_gate;
use crate::quantum::unitary::conj4;
use crate::quantum::Circuit;

/// Largest qubit count for the density matrix: 16·4¹⁰ bytes = 16 MiB per matrix (one or
/// two per rayon worker). The policies here have at most 8 qubits (1 MiB).
pub const MAX_DENSITY_QUBITS: usize = 10;

/// Bytes of one n-qubit density matrix of `Complex<f64>`.
pub fn density_bytes(n: usize) -> u128 {
    16u128 << (2 * n).min(120)
}

/// A zeroed dim²-entry matrix, or an error instead of an abort when memory is short.
pub(crate) fn alloc(n: usize) -> Result<Vec<C64>, NoiseError> {
    let len = 1usize << (2 * n);
    let mut v = Vec::new();
    v.try_reserve_exact(len)
        .map_err(|_| NoiseError::OutOfMemory {
            n,
            need: crate::quantum::circuit::human_bytes(density_bytes(n)),
        })?;
    v.resize(len, C64::new(0.0, 0.0));
    Ok(v)
}

/// Refuse sizes above [`MAX_DENSITY_QUBITS`] before allocating anything.
pub fn check_size(n: usize) -> Result<(), NoiseError> {
    if n > MAX_DENSITY_QUBITS {
        return Err(NoiseError::TooLarge {
            n,
            need: crate::quantum::circuit::human_bytes(density_bytes(n)),
        });
    }
    Ok(())
}

/// The gate on the row bits (qubits moved up by n) and its complex conjugate's angle.
fn row_gate(g: &Gate, n: usize) -> Gate {
    match *g {
        Gate::Rot { axis, q, angle } => Gate::Rot {
            axis,
            q: q + n,
            angle,
        },
        Gate::H(q) => Gate::H(q + n),
        Gate::X(q) => Gate::X(q + n),
        Gate::Cz(a, b) => Gate::Cz(a + n, b + n),
        Gate::Cnot(a, b) => Gate::Cnot(a + n, b + n),
        Gate::Rzz(a, b, angle) => Gate::Rzz(a + n, b + n, angle),
        Gate::Unitary2 { a, b, m } => Gate::Unitary2 {
            a: a + n,
            b: b + n,
            m,
        },
        _ => unreachable!(
            "{} is lowered onto primitives before it is simulated",
            g.name()
        ),
    }
}

fn conj_angle(g: &Gate, theta: f64) -> f64 {
    match g {
        Gate::Rot { axis: Axis::Y, .. } => theta,
        _ => -theta,
    }
}

/// ρ ↦ U ρ U† for the primitive gate `g` with angle `theta`.
pub fn apply_gate_dm(rho: &mut [C64], n: usize, g: &Gate, theta: f64) {
    apply_gate(rho, &row_gate(g, n), theta);
    match *g {
        Gate::Unitary2 { a, b, ref m } => {
            apply_gate(rho, &Gate::Unitary2 { a, b, m: conj4(m) }, 0.0)
        }
        _ => apply_gate(rho, g, conj_angle(g, theta)),
    }
}

/// The gate's channels: depolarizing on its qubits, then amplitude damping on each.
pub fn apply_noise_dm(rho: &mut [C64], n: usize, g: &Gate, model: &NoiseModel) {
    let qs = g.qubits();
    depolarize(rho, n, &qs, model.depolarizing().for_arity(qs.len()));
    let gamma = model.damping().for_arity(qs.len());
    for q in qs {
        damp(rho, n, q, gamma);
    }
}

/// The final ρ of one input row `x` (starting from |0…0⟩⟨0…0|).
pub fn simulate(
    c: &Circuit,
    params: &[f64],
    x: &[f64],
    model: &NoiseModel,
) -> Result<Vec<C64>, NoiseError> {
    simulate_gates(c.num_qubits(), &bound_gates(c, params, x), model)
}

/// The final ρ of a bound gate list on `n` qubits (starting from |0…0⟩⟨0…0|).
pub fn simulate_gates(
    n: usize,
    gates: &[(Gate, f64)],
    model: &NoiseModel,
) -> Result<Vec<C64>, NoiseError> {
    check_size(n)?;
    let mut rho = alloc(n)?;
    rho[0] = C64::new(1.0, 0.0);
    for (g, theta) in gates {
        apply_gate_dm(&mut rho, n, g, *theta);
        if !model.gates_are_ideal() {
            apply_noise_dm(&mut rho, n, g, model);
        }
    }
    Ok(rho)
}

/// Tr(ρ P) = Σ_x phase(x) ⟨x|ρ|x ⊕ flip⟩ for P|x⟩ = phase(x)|x ⊕ flip⟩.
pub fn pauli_expectation(rho: &[C64], n: usize, p: &PauliString) -> f64 {
    let dim = 1usize << n;
    (0..dim)
        .map(|x| (p.phase(x) * rho[x * dim + (x ^ p.x)]).re)
        .sum()
}

/// Exact ⟨O_k⟩ of ρ as read out with bit-flip rate `r` (Tr(ρ O_k) when r = 0).
pub fn observe(c: &Circuit, rho: &[C64], r: f64, h: &mut [f64]) {
    let n = c.num_qubits();
    for (hk, o) in h.iter_mut().zip(c.observables()) {
        *hk = o
            .terms
            .iter()
            .map(|(coef, p)| coef * readout_factor(r, p) * pauli_expectation(rho, n, p))
            .sum();
    }
}

/// `shots` shots of every measurement basis of ρ, each a cluster of one.
fn shots_dm(
    c: &Circuit,
    rho: &[C64],
    model: &NoiseModel,
    shots: u64,
    rng: &mut crate::rng::Rng,
) -> Result<Stats, NoiseError> {
    let n = c.num_qubits();
    let dim = 1usize << n;
    let groups = crate::quantum::shots::groups(c);
    let mut cdfs = vec![Vec::new(); groups.len()];
    let mut rotated: Option<Vec<C64>> = None;
    for ((basis, _), out) in groups.iter().zip(&mut cdfs) {
        let gates = basis_gates(basis);
        let r: &[C64] = if gates.is_empty() {
            rho
        } else {
            let buf = match &mut rotated {
                Some(b) => b,
                None => rotated.insert(alloc(n)?),
            };
            buf.copy_from_slice(rho);
            for (g, t) in &gates {
                apply_gate_dm(buf, n, g, *t);
            }
            buf
        };
        cdf((0..dim).map(|x| r[x * dim + x].re), out);
    }
    let k = c.num_outputs();
    let (mut stats, mut z) = (Stats::new(k), vec![0.0; k]);
    for _ in 0..shots {
        z.fill(0.0);
        draw_shot(&groups, &cdfs, model.readout(), rng, &mut z);
        stats.add_cluster(&z, 1);
    }
    Ok(stats)
}

/// One row's values and standard errors.
type Row = (Vec<f64>, Vec<f64>);

/// [`super::estimate`] by the density matrix: rows in parallel, one matrix each; shots of
/// row i draw from `crate::rng::stream(seed, i)`.
pub(crate) fn run(job: &Job) -> Result<Estimate, NoiseError> {
    let (c, model, sim) = (job.c, job.model, job.sim);
    check_size(c.num_qubits())?;
    let k = c.num_outputs();
    let rows: Result<Vec<Row>, NoiseError> = (0..job.batch)
        .into_par_iter()
        .map(|i| {
            let rho = simulate_gates(c.num_qubits(), &job.gates(i), model)?;
            let (mut h, mut err) = (vec![0.0; k], vec![0.0; k]);
            match sim.shots() {
                None => observe(c, &rho, model.readout(), &mut h),
                Some(s) => {
                    let mut rng = crate::rng::stream(sim.seed(), i as u64);
                    shots_dm(c, &rho, model, s, &mut rng)?.finish(&mut h, &mut err);
                }
            }
            Ok((h, err))
        })
        .collect();
    let (values, std_err) = rows?.into_iter().unzip::<_, _, Vec<_>, Vec<_>>();
    Ok(Estimate {
        values: values.concat(),
        std_err: std_err.concat(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantum::{Angle, Observable};

    #[test]
    fn too_many_qubits_are_refused_before_allocating() {
        let gates = vec![Gate::H(0)];
        let obs = vec![Observable::parse("Z0", 11).unwrap()];
        let c = Circuit::from_gates(11, 0, 0, gates, obs, vec![]).unwrap();
        let e = simulate(&c, &[], &[], &NoiseModel::ideal()).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("11 qubits needs 64 MiB") && msg.contains("use trajectories"),
            "{msg}"
        );
    }

    #[test]
    fn depolarized_rotation_matches_the_closed_form() {
        // RY(θ)|0⟩ then depolarizing p: ⟨Z⟩ = (1 − p) cos θ, ⟨X⟩ = (1 − p) sin θ.
        let (theta, p) = (0.9f64, 0.2);
        let g = Gate::Rot {
            axis: Axis::Y,
            q: 0,
            angle: Angle::Const(theta),
        };
        let obs = vec![
            Observable::parse("Z0", 1).unwrap(),
            Observable::parse("X0", 1).unwrap(),
        ];
        let c = Circuit::from_gates(1, 0, 0, vec![g], obs, vec![]).unwrap();
        let m = NoiseModel::parse(&format!("depolarizing:{p}")).unwrap();
        let rho = simulate(&c, &[], &[], &m).unwrap();
        let mut h = [0.0; 2];
        observe(&c, &rho, 0.0, &mut h);
        assert!((h[0] - (1.0 - p) * theta.cos()).abs() < 1e-15);
        assert!((h[1] - (1.0 - p) * theta.sin()).abs() < 1e-15);
    }
}
