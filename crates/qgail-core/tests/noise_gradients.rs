//! Gradients of noisy expectations (`noise/gradient.md`): on random circuits of every gate
//! kind (the named gates lowered onto primitives included) under random noise models (depolarizing, amplitude damping, readout), the exact
//! adjoint sweep on the density matrix agrees with the exact noisy parameter-shift rule to
//! 1e-10 and with central finite differences of `noise::expectations`; the finite-shot
//! parameter-shift estimator is seeded per row and run (identical under any thread count)
//! and unbiased.

mod common_gates;

use proptest::prelude::*;
use qgail_core::noise::{self, adjoint, shift, NoiseModel, Rates, Simulation};
use qgail_core::quantum::{Angle, Axis, Circuit, Gate, Observable, Scale, Vjp};
use rand::Rng as _;

fn random_angle(rng: &mut qgail_core::rng::Rng, np: usize, ni: usize) -> Angle {
    match rng.random_range(0..4) {
        0 => Angle::Const(rng.random_range(-3.0..3.0)),
        1 if ni > 0 => Angle::Input {
            input: rng.random_range(0..ni),
            scale: Scale::Fixed(rng.random_range(-2.0..2.0)),
        },
        2 if ni > 0 => Angle::Input {
            input: rng.random_range(0..ni),
            scale: Scale::Param(rng.random_range(0..np)),
        },
        _ => Angle::Param(rng.random_range(0..np)),
    }
}

fn random_obs(rng: &mut qgail_core::rng::Rng, n: usize) -> Observable {
    let text: Vec<String> = (0..rng.random_range(1..3))
        .map(|_| {
            let s: String = (0..n)
                .map(|_| ['I', 'X', 'Y', 'Z'][rng.random_range(0..4)])
                .collect();
            format!("{:.3}*{s}", rng.random_range(-1.5..1.5))
        })
        .collect();
    Observable::parse(&text.join(" + "), n).unwrap()
}

/// A random gate-list circuit over every gate kind (≤ 4 qubits, < 16 gates).
fn random_circuit(seed: u64) -> Circuit {
    let mut rng = qgail_core::rng::rng(seed);
    let n = rng.random_range(1..=4usize);
    let ni = rng.random_range(0..=2usize);
    let np = rng.random_range(1..=4usize);
    let mut gates = Vec::new();
    for _ in 0..rng.random_range(1..16) {
        let q = rng.random_range(0..n);
        let mut r = rng.random_range(0..n.max(2) - 1);
        if r >= q {
            r += 1;
        }
        let axis = [Axis::X, Axis::Y, Axis::Z][rng.random_range(0..3)];
        gates.push(match rng.random_range(0..10) {
            8 | 9 => common_gates::random_named_gate(&mut rng, q, r, n >= 2, &mut |g| {
                random_angle(g, np, ni)
            }),
            5 if n >= 2 => Gate::Cz(q, r),
            6 if n >= 2 => Gate::Cnot(q, r),
            7 if n >= 2 => Gate::Rzz(q, r, random_angle(&mut rng, np, ni)),
            3 => Gate::H(q),
            4 => Gate::X(q),
            _ => Gate::Rot {
                axis,
                q,
                angle: random_angle(&mut rng, np, ni),
            },
        });
    }
    let obs = (0..rng.random_range(1..=2))
        .map(|_| random_obs(&mut rng, n))
        .collect();
    Circuit::from_gates(n, ni, np, gates, obs, Vec::new()).unwrap()
}

fn random_model(rng: &mut qgail_core::rng::Rng) -> NoiseModel {
    let mut rate = |hi: f64| {
        if rng.random_range(0..4) == 0 {
            0.0
        } else {
            rng.random_range(0.0..hi)
        }
    };
    let d = Rates {
        one_qubit: rate(0.2),
        two_qubit: rate(0.3),
    };
    let a = Rates {
        one_qubit: rate(0.2),
        two_qubit: rate(0.2),
    };
    NoiseModel::new(d, a, rate(0.1)).unwrap()
}

struct Case {
    c: Circuit,
    m: NoiseModel,
    p: Vec<f64>,
    x: Vec<f64>,
    b: usize,
    cot: Vec<f64>,
}

fn case(seed: u64) -> Case {
    let c = random_circuit(seed);
    let mut rng = qgail_core::rng::stream(seed, 7);
    let m = random_model(&mut rng);
    let (ni, k, np) = (c.num_inputs(), c.num_outputs(), c.num_params());
    let b = if ni == 0 {
        1
    } else {
        rng.random_range(1..=3usize)
    };
    let p = (0..np).map(|_| rng.random_range(-3.2..3.2)).collect();
    let x = (0..b * ni).map(|_| rng.random_range(-2.0..2.0)).collect();
    let cot = (0..b * k).map(|_| rng.random_range(-1.0..1.0)).collect();
    Case { c, m, p, x, b, cot }
}

/// Σ_b Σ_k cot[b,k] h_k by the plain noisy simulation.
fn loss(t: &Case, p: &[f64], x: &[f64]) -> f64 {
    let sim = Simulation::density_matrix();
    let h = noise::expectations(&t.c, p, x, t.b, &t.m, &sim).unwrap();
    h.iter().zip(&t.cot).map(|(a, w)| a * w).sum()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + b.abs())
}

fn check(seed: u64) {
    let t = case(seed);
    let adj = adjoint::vjp(&t.c, &t.p, &t.x, t.b, &t.cot, &t.m).unwrap();
    let exact = Simulation::density_matrix();
    let sh = shift::vjp(&t.c, &t.p, &t.x, t.b, &t.cot, &t.m, &exact).unwrap();
    let fwd = noise::expectations(&t.c, &t.p, &t.x, t.b, &t.m, &exact).unwrap();
    for (a, f) in adj.out.iter().zip(&fwd) {
        assert!((a - f).abs() < 1e-12, "seed {seed}: h {a} vs {f}");
    }
    let (
        Vjp {
            dparams, dinputs, ..
        },
        s,
    ) = (adj, sh);
    for (a, b) in dparams
        .iter()
        .chain(&dinputs)
        .zip(s.dparams.iter().chain(&s.dinputs))
    {
        assert!(
            (a - b).abs() < 1e-10,
            "seed {seed}: adjoint {a} vs shift {b}"
        );
    }
    // Central differences: error O(ε² f''') plus rounding O(1e-16/ε), scaled by the size.
    let eps = 1e-5;
    for j in 0..t.p.len() {
        let at = |d: f64| {
            let mut q = t.p.clone();
            q[j] += d;
            loss(&t, &q, &t.x)
        };
        let fd = (at(eps) - at(-eps)) / (2.0 * eps);
        assert!(
            close(dparams[j], fd, 1e-7),
            "seed {seed}: param {j}: {} vs fd {fd}",
            dparams[j]
        );
    }
    for j in 0..t.x.len() {
        let at = |d: f64| {
            let mut y = t.x.clone();
            y[j] += d;
            loss(&t, &t.p, &y)
        };
        let fd = (at(eps) - at(-eps)) / (2.0 * eps);
        assert!(
            close(dinputs[j], fd, 1e-7),
            "seed {seed}: input {j}: {} vs fd {fd}",
            dinputs[j]
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn adjoint_equals_parameter_shift_and_finite_differences(seed in 0u64..1_000_000) {
        check(seed);
    }
}

#[test]
fn a_few_fixed_circuits() {
    for seed in 0..8 {
        check(seed);
    }
}

fn shots_vjp(t: &Case, shots: u64, seed: u64) -> Vjp {
    let sim = Simulation::density_matrix()
        .with_shots(shots)
        .unwrap()
        .with_seed(seed);
    shift::vjp(&t.c, &t.p, &t.x, t.b, &t.cot, &t.m, &sim).unwrap()
}

#[test]
fn shot_gradients_are_identical_under_any_thread_count() {
    let t = case(11);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let v = shots_vjp(&t, 200, 5);
                (v.out, v.dparams, v.dinputs)
            })
    };
    let one = run(1);
    assert_eq!(one, run(3));
    assert_ne!(one, {
        let v = shots_vjp(&t, 200, 6);
        (v.out, v.dparams, v.dinputs)
    });
    // Trajectories with shots too.
    let traj = |threads: usize| {
        let sim = Simulation::trajectories(16)
            .unwrap()
            .with_shots(64)
            .unwrap()
            .with_seed(2);
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                shift::vjp(&t.c, &t.p, &t.x, t.b, &t.cot, &t.m, &sim)
                    .unwrap()
                    .dparams
            })
    };
    assert_eq!(traj(1), traj(3));
}

#[test]
fn shot_gradients_are_unbiased() {
    // The mean of R independent shot gradients against the exact one, within 5 standard
    // errors of that mean (estimated from the R samples).
    let t = case(3);
    let exact = adjoint::vjp(&t.c, &t.p, &t.x, t.b, &t.cot, &t.m).unwrap();
    let reps = 40;
    let samples: Vec<Vec<f64>> = (0..reps)
        .map(|s| {
            let v = shots_vjp(&t, 500, 100 + s);
            v.dparams.into_iter().chain(v.dinputs).collect()
        })
        .collect();
    let want: Vec<f64> = exact
        .dparams
        .iter()
        .chain(&exact.dinputs)
        .copied()
        .collect();
    for (j, w) in want.iter().enumerate() {
        let col: Vec<f64> = samples.iter().map(|s| s[j]).collect();
        let mean = col.iter().sum::<f64>() / reps as f64;
        let var = col.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (reps as f64 - 1.0);
        let se = (var / reps as f64).sqrt();
        assert!(
            (mean - w).abs() <= 5.0 * se + 1e-12,
            "component {j}: {mean} ± {se} vs {w}"
        );
    }
}
