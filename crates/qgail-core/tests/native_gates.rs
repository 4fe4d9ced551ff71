//! The named gates (PennyLane's `Rot`, `PhaseShift`, Y, Z, S, T and adjoints, CRX, CRY,
//! CRZ, `IsingXX`, `IsingYY`, one- and two-qubit unitaries): their lowering onto
//! primitives is each gate's textbook matrix (exactly for the controlled rotations, up to
//! a global phase otherwise); the fused kernels (scalar and lanes, batches wider than the
//! lanes, parameter and input angles) agree with the textbook simulator to 1e-12; the
//! adjoint gradients with the reference adjoint, the parameter-shift rule and finite
//! differences. `native_gates_io.rs` reads them from the spec and OpenQASM and runs them
//! noisy; `native_gates_pennylane.rs` checks them against PennyLane's `default.qubit`.

mod common_gates;

use num_complex::Complex64 as C64;
use proptest::prelude::*;
use qgail_core::quantum::batch::Kernel;
use qgail_core::quantum::{
    adjoint_ref, batch, lower, shift, state, textbook, Angle, Axis, Circuit, Fixed1, Gate,
    Observable, Scale,
};

/// The matrix product of the primitives of `g` (their textbook matrices), on qubits 0, 1.
fn lowered_matrix(g: &Gate) -> Vec<C64> {
    let n = g.qubits().len();
    let dim = 1 << n;
    let mut prims = Vec::new();
    lower::lower(g, &mut prims);
    let obs = vec![Observable::parse("Z0", n).unwrap()];
    let c = Circuit::from_gates(n, 0, 0, prims, obs, Vec::new()).unwrap();
    // Column j of the product: the primitives applied to basis state j. `textbook::matrix`
    // indexes qubit 0 (the first of `qubits`) as the high bit, state vectors as bit 0.
    let mut m = vec![C64::new(0.0, 0.0); dim * dim];
    for j in 0..dim {
        let mut psi = vec![C64::new(0.0, 0.0); dim];
        psi[swap_bits(j, n)] = C64::new(1.0, 0.0);
        for p in c.gates() {
            let theta = p.angle().map_or(0.0, |a| a.value(&[], &[]));
            state::apply_gate(&mut psi, p, theta);
        }
        for i in 0..dim {
            m[i * dim + j] = psi[swap_bits(i, n)];
        }
    }
    m
}

/// Matrix index (first qubit high) ↔ state index (qubit 0 low) on `n` ≤ 2 qubits.
fn swap_bits(i: usize, n: usize) -> usize {
    if n == 2 {
        ((i & 1) << 1) | (i >> 1)
    } else {
        i
    }
}

/// `a = e^{iα} b`; returns the phase.
fn phase_between(a: &[C64], b: &[C64]) -> C64 {
    let k = (0..a.len())
        .max_by(|&i, &j| b[i].norm().total_cmp(&b[j].norm()))
        .unwrap();
    let ph = a[k] / b[k];
    assert!((ph.norm() - 1.0).abs() < 1e-12, "{a:?} vs {b:?}");
    for (x, y) in a.iter().zip(b) {
        assert!((x - ph * y).norm() < 1e-12, "{a:?} vs {b:?}");
    }
    ph
}

fn every_named_gate(a: Angle) -> Vec<Gate> {
    let mut r = qgail_core::rng::rng(11);
    let u1 = common_gates::random_unitary(&mut r, 2);
    let u2 = common_gates::random_unitary(&mut r, 4);
    let mut gates = vec![
        Gate::Euler {
            q: 0,
            angles: [a, Angle::Const(-1.3), Angle::Const(2.9)],
        },
        Gate::Phase(0, a),
        Gate::Unitary1 {
            q: 0,
            m: [u1[0], u1[1], u1[2], u1[3]],
        },
        Gate::Unitary2 {
            a: 0,
            b: 1,
            m: std::array::from_fn(|k| u2[k]),
        },
    ];
    gates.extend(Fixed1::ALL.map(|f| Gate::Fixed(f, 0)));
    for axis in [Axis::X, Axis::Y, Axis::Z] {
        gates.push(Gate::Controlled {
            axis,
            c: 0,
            t: 1,
            angle: a,
        });
        gates.push(Gate::Ising {
            axis,
            a: 0,
            b: 1,
            angle: a,
        });
    }
    gates
}

#[test]
fn lowering_is_the_textbook_matrix() {
    for theta in [0.0, 0.61, -2.3, 4.0] {
        for g in every_named_gate(Angle::Const(theta)) {
            let want = textbook::matrix(&g, &[], &[]);
            let got = lowered_matrix(&g);
            let ph = phase_between(&got, &want);
            if matches!(g, Gate::Controlled { .. }) {
                // A controlled gate is exact: its phase would be a relative one on top of
                // anything it is built into.
                assert!((ph - 1.0).norm() < 1e-12, "{g:?}: phase {ph}");
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Scalar and lane kernels (a batch wider than the 8 lanes) against the textbook
    /// simulator to 1e-12, and their VJP against the reference adjoint to 1e-10.
    #[test]
    fn kernels_agree_with_the_textbook_simulator(seed in any::<u64>(), n in 2usize..=5, b in 9usize..=19) {
        let c = common_gates::random_named_circuit(seed, n, 14);
        let (p, x, cot) = common_gates::values(&c, seed, b);
        let (ni, k) = (c.num_inputs(), c.num_outputs());
        let want = adjoint_ref::vjp(&c, &p, &x, b, &cot).unwrap();
        for kernel in [Kernel::Scalar, Kernel::Lanes] {
            let mut h = vec![0.0; b * k];
            batch::forward_with(kernel, &c, &p, &x, b, &mut h).unwrap();
            for i in 0..b {
                let t = state::expectations(&c, &p, &x[i * ni..(i + 1) * ni]);
                for (a, w) in h[i * k..(i + 1) * k].iter().zip(&t) {
                    prop_assert!((a - w).abs() < 1e-12, "{:?} {} vs textbook {}", kernel, a, w);
                }
            }
            let got = batch::vjp_with(kernel, &c, &p, &x, b, &cot).unwrap();
            for (a, w) in got.dparams.iter().zip(&want.dparams).chain(got.dinputs.iter().zip(&want.dinputs)) {
                prop_assert!((a - w).abs() < 1e-10, "{:?} gradient {} vs reference {}", kernel, a, w);
            }
        }
    }

    /// The adjoint VJP against the parameter-shift rule (1e-10) and central differences of
    /// the textbook simulator.
    #[test]
    fn gradients_agree_with_shifts_and_differences(seed in any::<u64>(), n in 1usize..=3) {
        let c = common_gates::random_named_circuit(seed, n.max(2), 8);
        let b = 3;
        let (p, x, cot) = common_gates::values(&c, seed, b);
        let (ni, k) = (c.num_inputs(), c.num_outputs());
        let adj = batch::vjp(&c, &p, &x, b, &cot).unwrap();
        let sh = shift::vjp(&c, &p, &x, b, &cot).unwrap();
        let loss = |p: &[f64], x: &[f64]| -> f64 {
            (0..b).map(|i| {
                let h = state::expectations(&c, p, &x[i * ni..(i + 1) * ni]);
                h.iter().zip(&cot[i * k..(i + 1) * k]).map(|(a, w)| a * w).sum::<f64>()
            }).sum()
        };
        let eps = 1e-5;
        let (np, nx) = (p.len(), x.len());
        for j in 0..np {
            let (mut hi, mut lo) = (p.clone(), p.clone());
            hi[j] += eps;
            lo[j] -= eps;
            let fd = (loss(&hi, &x) - loss(&lo, &x)) / (2.0 * eps);
            prop_assert!((adj.dparams[j] - sh.dparams[j]).abs() < 1e-10);
            prop_assert!((adj.dparams[j] - fd).abs() < 1e-8 * (1.0 + fd.abs()), "param {}: {} vs FD {}", j, adj.dparams[j], fd);
        }
        for j in 0..nx {
            let (mut hi, mut lo) = (x.clone(), x.clone());
            hi[j] += eps;
            lo[j] -= eps;
            let fd = (loss(&p, &hi) - loss(&p, &lo)) / (2.0 * eps);
            prop_assert!((adj.dinputs[j] - sh.dinputs[j]).abs() < 1e-10);
            prop_assert!((adj.dinputs[j] - fd).abs() < 1e-8 * (1.0 + fd.abs()), "input {}: {} vs FD {}", j, adj.dinputs[j], fd);
        }
    }
}

/// A controlled rotation whose angle is an encoded input with a trainable scale: the half
/// angles carry a coefficient on the scale (`Scale::ParamTimes`), whose chain rule gives
/// ∂/∂λ and ∂/∂s.
#[test]
fn a_controlled_rotation_of_an_input_with_a_trainable_scale() {
    for axis in [Axis::X, Axis::Y, Axis::Z] {
        let gates = vec![
            Gate::H(0),
            Gate::Rot {
                axis: Axis::X,
                q: 1,
                angle: Angle::Param(1),
            },
            Gate::Controlled {
                axis,
                c: 0,
                t: 1,
                angle: Angle::Input {
                    input: 0,
                    scale: Scale::Param(0),
                },
            },
        ];
        let obs = vec![Observable::parse("X1 + Y1 + Z1 + Z0 Y1", 2).unwrap()];
        let c = Circuit::from_gates(2, 1, 2, gates, obs, Vec::new()).unwrap();
        let (p, x) = ([0.7, 0.4], [1.3, -0.8, 2.1]);
        let cot = [1.0, -0.5, 0.25];
        let v = batch::vjp(&c, &p, &x, 3, &cot).unwrap();
        let loss = |p: &[f64], x: &[f64]| -> f64 {
            (0..3)
                .map(|i| cot[i] * state::expectations(&c, p, &x[i..i + 1])[0])
                .sum()
        };
        let eps = 1e-6;
        let fd_p = (loss(&[p[0] + eps, p[1]], &x) - loss(&[p[0] - eps, p[1]], &x)) / (2.0 * eps);
        assert!(
            (v.dparams[0] - fd_p).abs() < 1e-8,
            "{axis:?}: {} vs {fd_p}",
            v.dparams[0]
        );
        for (i, d) in v.dinputs.iter().enumerate() {
            let (mut hi, mut lo) = (x, x);
            hi[i] += eps;
            lo[i] -= eps;
            let fd = (loss(&p, &hi) - loss(&p, &lo)) / (2.0 * eps);
            assert!((d - fd).abs() < 1e-8, "{axis:?}: {d} vs {fd}");
        }
    }
}
