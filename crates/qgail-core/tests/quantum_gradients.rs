//! Property tests: on random circuits (every gate kind, the named gates lowered onto
//! primitives included, every topology, convention and angle kind, random inputs) the adjoint VJP, the parameter-shift VJP and central finite
//! differences agree to 1e-8; every fused batch kernel (scalar, SIMD lanes, product
//! state) agrees with the gate-by-gate reference adjoint (`quantum::adjoint_ref`) to
//! 1e-10; the state norm stays 1.

mod common_gates;

use proptest::prelude::*;
use qgail_core::quantum::batch::Kernel;
use qgail_core::quantum::{
    adjoint_ref, batch, shift, state, Angle, AnsatzConfig, Axis, Circuit, Convention,
    EntanglerKind, Gate, Observable, Scale, Topology, Vjp,
};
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

fn random_pauli_obs(rng: &mut qgail_core::rng::Rng, n: usize) -> Observable {
    let terms = rng.random_range(1..3);
    let text: Vec<String> = (0..terms)
        .map(|_| {
            let s: String = (0..n)
                .map(|_| ['I', 'X', 'Y', 'Z'][rng.random_range(0..4)])
                .collect();
            format!("{:.3}*{s}", rng.random_range(-1.5..1.5))
        })
        .collect();
    Observable::parse(&text.join(" + "), n).unwrap()
}

/// A random gate-list circuit over every gate kind (`max_n` qubits at most, `max_g` gates;
/// `two` = whether two-qubit gates may occur).
fn random_circuit_with(seed: u64, max_n: usize, max_g: usize, two: bool) -> Circuit {
    let mut rng = qgail_core::rng::rng(seed);
    let n = rng.random_range(1..=max_n);
    let ni = rng.random_range(0..=3usize);
    let np = rng.random_range(1..=5usize);
    let mut gates = Vec::new();
    for _ in 0..rng.random_range(1..max_g) {
        let q = rng.random_range(0..n);
        let mut r = rng.random_range(0..n.max(2) - 1);
        if r >= q {
            r += 1;
        }
        let two = two && n >= 2;
        let axis = [Axis::X, Axis::Y, Axis::Z][rng.random_range(0..3)];
        gates.push(match rng.random_range(0..11) {
            8..=10 => common_gates::random_named_gate(&mut rng, q, r, two, &mut |g| {
                random_angle(g, np, ni)
            }),
            5 if two => Gate::Cz(q, r),
            6 if two => Gate::Cnot(q, r),
            7 if two => Gate::Rzz(q, r, random_angle(&mut rng, np, ni)),
            3 => Gate::H(q),
            4 => Gate::X(q),
            _ => Gate::Rot {
                axis,
                q,
                angle: random_angle(&mut rng, np, ni),
            },
        });
    }
    let obs = (0..rng.random_range(1..=3))
        .map(|_| random_pauli_obs(&mut rng, n))
        .collect();
    Circuit::from_gates(n, ni, np, gates, obs, Vec::new()).unwrap()
}

fn random_circuit(seed: u64) -> Circuit {
    random_circuit_with(seed, 4, 24, true)
}

fn random_ansatz(seed: u64) -> Circuit {
    let mut rng = qgail_core::rng::rng(seed);
    let n = rng.random_range(1..=6usize);
    let obs: Vec<String> = (0..rng.random_range(1..=2))
        .map(|_| random_pauli_obs(&mut rng, n).to_text(n))
        .collect();
    let cfg = AnsatzConfig {
        qubits: n,
        layers: rng.random_range(1..=3),
        convention: [Convention::Paper, Convention::EncodeFirst][rng.random_range(0..2)],
        entangler: [EntanglerKind::Cz, EntanglerKind::Cnot, EntanglerKind::Zz]
            [rng.random_range(0..3)],
        topology: [Topology::Linear, Topology::Circular, Topology::Full][rng.random_range(0..3)],
        final_entangler: [None, Some(true), Some(false)][rng.random_range(0..3)],
        observables: obs,
        freeze_lambda: rng.random(),
        lambda_value: rng.random_range(0.5..1.5),
    };
    cfg.build().unwrap()
}

/// Σ_b Σ_k cot[b,k] h_k(s_b) by the reference simulator.
fn loss(c: &Circuit, p: &[f64], x: &[f64], b: usize, cot: &[f64]) -> f64 {
    let (ni, k) = (c.num_inputs(), c.num_outputs());
    (0..b)
        .map(|i| {
            let h = state::expectations(c, p, &x[i * ni..(i + 1) * ni]);
            h.iter()
                .zip(&cot[i * k..(i + 1) * k])
                .map(|(a, w)| a * w)
                .sum::<f64>()
        })
        .sum()
}

fn check_all(c: &Circuit, seed: u64) {
    let mut rng = qgail_core::rng::stream(seed, 99);
    let b = 1 + (seed % 7) as usize;
    let (ni, k, np) = (c.num_inputs(), c.num_outputs(), c.num_params());
    let p: Vec<f64> = (0..np).map(|_| rng.random_range(-3.2..3.2)).collect();
    let x: Vec<f64> = (0..b * ni).map(|_| rng.random_range(-2.0..2.0)).collect();
    let cot: Vec<f64> = (0..b * k).map(|_| rng.random_range(-1.0..1.0)).collect();
    let bb = if ni == 0 { 1 } else { b };
    let cot = &cot[..bb * k];

    // Fused kernels = reference simulator; norm 1.
    let mut h = vec![0.0; bb * k];
    batch::forward(c, &p, &x, bb, &mut h).unwrap();
    for i in 0..bb {
        let xi = &x[i * ni..(i + 1) * ni];
        let psi = state::simulate(c, &p, xi, None);
        assert!((state::norm_sqr(&psi) - 1.0).abs() < 1e-12);
        let want = state::expectations(c, &p, xi);
        for (a, w) in h[i * k..(i + 1) * k].iter().zip(&want) {
            assert!((a - w).abs() < 1e-12, "forward {a} vs {w}");
        }
    }
    let Vjp {
        out,
        dparams: dp,
        dinputs: dx,
    } = batch::vjp(c, &p, &x, bb, cot).unwrap();
    let Vjp {
        dparams: dp2,
        dinputs: dx2,
        ..
    } = shift::vjp(c, &p, &x, bb, cot).unwrap();
    let eps = 1e-5;
    let fd = |f: &dyn Fn(f64) -> f64| (f(eps) - f(-eps)) / (2.0 * eps);
    // The central difference's own error (eps² f'''/6, plus rounding) grows with the
    // derivative's size (1.1e-8 was seen at a derivative of 4.5); the exact methods are
    // held to 1e-10 against each other.
    let fd_tol = |g: f64| 1e-8 * (1.0 + g.abs());
    for j in 0..np {
        let g_fd = fd(&|d| {
            let mut q = p.clone();
            q[j] += d;
            loss(c, &q, &x, bb, cot)
        });
        assert!(
            (dp[j] - dp2[j]).abs() < 1e-10,
            "param {j}: adjoint {} vs shift {}",
            dp[j],
            dp2[j]
        );
        assert!(
            (dp[j] - g_fd).abs() < fd_tol(g_fd),
            "param {j}: adjoint {} vs FD {g_fd}",
            dp[j]
        );
    }
    for j in 0..bb * ni {
        let g_fd = fd(&|d| {
            let mut y = x.clone();
            y[j] += d;
            loss(c, &p, &y, bb, cot)
        });
        assert!(
            (dx[j] - dx2[j]).abs() < 1e-10,
            "input {j}: adjoint {} vs shift {}",
            dx[j],
            dx2[j]
        );
        assert!(
            (dx[j] - g_fd).abs() < fd_tol(g_fd),
            "input {j}: adjoint {} vs FD {g_fd}",
            dx[j]
        );
    }
    for (a, w) in out.iter().zip(&h) {
        assert!((a - w).abs() < 1e-12);
    }
    check_kernels(c, &p, &x, bb, cot);
}

/// Every kernel against the reference adjoint, to 1e-10.
/// A recorded forward pass then the reverse sweep alone gives `vjp`'s result bit for bit.
fn check_recorded(c: &Circuit, p: &[f64], x: &[f64], b: usize, cot: &[f64]) {
    let full = batch::vjp(c, p, x, b, cot).unwrap();
    let mut fwd = vec![0.0; full.out.len()];
    let Some(rec) = batch::forward_recorded(c, p, x, b, &mut fwd).unwrap() else {
        assert_eq!(
            Kernel::auto(c),
            Kernel::Scalar,
            "only the scalar kernel keeps nothing"
        );
        return;
    };
    assert_eq!(fwd, full.out);
    assert!(rec.matches(p, x));
    if let Some((first, rest)) = p.split_first() {
        let other: Vec<f64> = std::iter::once(first + 1.0)
            .chain(rest.iter().copied())
            .collect();
        assert!(!rec.matches(&other, x));
    }
    assert_eq!(batch::vjp_recorded(c, rec, b, cot).unwrap(), full);
    // Later records reuse the buffers of the records swept back before them (what those
    // held must not leak into the new pass): other parameters and inputs, twice.
    for round in 1..=2 {
        let shift = |v: &[f64]| -> Vec<f64> {
            v.iter()
                .enumerate()
                .map(|(i, a)| a + 0.1 * round as f64 * (1.0 + (i % 3) as f64))
                .collect()
        };
        let (p2, x2) = (shift(p), shift(x));
        let full = batch::vjp(c, &p2, &x2, b, cot).unwrap();
        let mut fwd = vec![0.0; full.out.len()];
        let rec = batch::forward_recorded(c, &p2, &x2, b, &mut fwd)
            .unwrap()
            .expect("the same circuit and batch keep a record again");
        assert_eq!(fwd, full.out);
        assert_eq!(batch::vjp_recorded(c, rec, b, cot).unwrap(), full);
    }
}

fn check_kernels(c: &Circuit, p: &[f64], x: &[f64], b: usize, cot: &[f64]) {
    check_recorded(c, p, x, b, cot);
    let want = adjoint_ref::vjp(c, p, x, b, cot).unwrap();
    for kernel in [Kernel::Scalar, Kernel::Lanes, Kernel::Product] {
        let got = batch::vjp_with(kernel, c, p, x, b, cot).unwrap();
        let mut fwd = vec![0.0; want.out.len()];
        batch::forward_with(kernel, c, p, x, b, &mut fwd).unwrap();
        let pairs = [
            ("h", &got.out, &want.out),
            ("forward h", &fwd, &want.out),
            ("dparams", &got.dparams, &want.dparams),
            ("dinputs", &got.dinputs, &want.dinputs),
        ];
        for (what, g, w) in pairs {
            assert_eq!(g.len(), w.len());
            for (i, (a, r)) in g.iter().zip(w.iter()).enumerate() {
                assert!(
                    (a - r).abs() < 1e-10,
                    "{kernel:?} {what}[{i}]: {a} vs reference {r}"
                );
            }
        }
    }
}

/// Random inputs, parameters and cotangents for `check_kernels`.
fn check_kernels_random(c: &Circuit, seed: u64, b: usize) {
    let mut rng = qgail_core::rng::stream(seed, 7);
    let (ni, k, np) = (c.num_inputs(), c.num_outputs(), c.num_params());
    let b = if ni == 0 { 1 } else { b };
    let p: Vec<f64> = (0..np).map(|_| rng.random_range(-3.2..3.2)).collect();
    let x: Vec<f64> = (0..b * ni).map(|_| rng.random_range(-2.0..2.0)).collect();
    let cot: Vec<f64> = (0..b * k).map(|_| rng.random_range(-1.0..1.0)).collect();
    check_kernels(c, &p, &x, b, &cot);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn gradients_agree_on_random_gate_lists(seed in any::<u64>()) {
        let c = random_circuit(seed);
        check_all(&c, seed);
    }

    #[test]
    fn gradients_agree_on_random_ansatz(seed in any::<u64>()) {
        let c = random_ansatz(seed);
        check_all(&c, seed);
    }

    /// Larger gate lists (up to 7 qubits, so two-qubit passes meet every pair of bit
    /// positions, and batches that pad the last SIMD group).
    #[test]
    fn kernels_agree_with_the_reference_on_larger_circuits(seed in any::<u64>(), b in 1usize..20) {
        let c = random_circuit_with(seed, 7, 60, true);
        check_kernels_random(&c, seed, b);
    }

    /// Circuits without two-qubit gates (product states: the product kernel), some with a
    /// trailing diagonal that compilation drops for diagonal observables.
    #[test]
    fn kernels_agree_with_the_reference_on_product_circuits(seed in any::<u64>(), b in 1usize..12) {
        let c = random_circuit_with(seed, 6, 30, false);
        check_kernels_random(&c, seed, b);
        let mut gates = c.gates().to_vec();
        let n = c.num_qubits();
        if n >= 2 {
            gates.push(Gate::Cz(0, n - 1));
            gates.push(Gate::Rzz(n - 1, 0, Angle::Param(0)));
        }
        let obs: Vec<Observable> = (0..n).map(|q| Observable::parse(&format!("Z{q}"), n).unwrap()).collect();
        let d = Circuit::from_gates(n, c.num_inputs(), c.num_params(), gates, obs, Vec::new()).unwrap();
        check_kernels_random(&d, seed, b);
    }
}

#[test]
fn a_recorded_forward_gives_the_same_vjp_over_many_chunks() {
    // Batches over several chunks of 32 with a padded last group, on the lane kernel (an
    // entangling ansatz) and the product kernel (one encoding and one variational layer
    // with diagonal observables: the sensor policy's shape).
    let lanes = AnsatzConfig::new(4, 3, "Z0 Z1 Z2 Z3").build().unwrap();
    let mut cfg = AnsatzConfig::new(5, 1, "Z0");
    cfg.observables = (0..5).map(|q| format!("Z{q}")).collect();
    cfg.convention = Convention::EncodeFirst;
    let product = cfg.build().unwrap();
    assert_eq!(Kernel::auto(&lanes), Kernel::Lanes);
    assert_eq!(Kernel::auto(&product), Kernel::Product);
    for c in [lanes, product] {
        let mut rng = qgail_core::rng::stream(5, 1);
        let (ni, k, b) = (c.num_inputs(), c.num_outputs(), 101);
        let p = c.init_params(2);
        let x: Vec<f64> = (0..b * ni).map(|_| rng.random_range(-2.0..2.0)).collect();
        let cot: Vec<f64> = (0..b * k).map(|_| rng.random_range(-1.0..1.0)).collect();
        check_recorded(&c, &p, &x, b, &cot);
    }
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let c = AnsatzConfig::new(4, 3, "Z0 Z1 Z2 Z3").build().unwrap();
    let p = c.init_params(5);
    let b = 301;
    let x: Vec<f64> = (0..b * 4).map(|i| (i as f64 * 0.37).sin()).collect();
    let cot = vec![1.0; b];
    let run = |t: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .unwrap();
        pool.install(|| {
            let r = batch::vjp(&c, &p, &x, b, &cot).unwrap();
            (r.out, r.dparams, r.dinputs)
        })
    };
    let (o, dp, dx) = run(1);
    assert_eq!((o.clone(), dp.clone(), dx.clone()), run(3));
    // Many SIMD groups and a padded tail: the lane kernel equals the scalar kernel.
    let Vjp {
        out: o2,
        dparams: dp2,
        dinputs: dx2,
    } = batch::vjp_with(batch::Kernel::Scalar, &c, &p, &x, b, &cot).unwrap();
    for (a, w) in o
        .iter()
        .zip(&o2)
        .chain(dp.iter().zip(&dp2))
        .chain(dx.iter().zip(&dx2))
    {
        assert!((a - w).abs() < 1e-11 * (1.0 + w.abs()), "{a} vs {w}");
    }
}

#[test]
fn a_circuit_without_parameters_gets_input_gradients_from_every_kernel() {
    // No trainable parameter: each chunk's partial slot holds only the lane kernel's Σλ (or
    // nothing at all for the other kernels).
    let input = |i| Angle::Input {
        input: i,
        scale: Scale::Fixed(0.8),
    };
    let gates = vec![
        Gate::Rot {
            axis: Axis::Y,
            q: 0,
            angle: input(0),
        },
        Gate::Rot {
            axis: Axis::X,
            q: 1,
            angle: input(1),
        },
        Gate::Cz(0, 1),
        Gate::Rot {
            axis: Axis::Y,
            q: 2,
            angle: Angle::Const(0.4),
        },
        Gate::Cz(1, 2),
        Gate::Rot {
            axis: Axis::Z,
            q: 2,
            angle: input(0),
        },
    ];
    let obs = ["Z0", "Z1 Z2"]
        .map(|o| Observable::parse(o, 3).unwrap())
        .to_vec();
    let c = Circuit::from_gates(3, 2, 0, gates, obs, Vec::new()).unwrap();
    assert_eq!(c.num_params(), 0);
    for b in [1, 37, 100] {
        let x: Vec<f64> = (0..b * 2).map(|i| (i as f64 * 0.29).cos()).collect();
        let cot: Vec<f64> = (0..b * 2).map(|i| (i as f64 * 0.53).sin()).collect();
        check_kernels(&c, &[], &x, b, &cot);
    }
}
