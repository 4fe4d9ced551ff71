//! The named gates (PennyLane's `Rot`, `PhaseShift`, Y, Z, S, T and adjoints, CRX, CRY,
//! CRZ, `IsingXX`, `IsingYY`, one- and two-qubit unitaries): their lowering onto
//! primitives is each gate's textbook matrix (exactly for the controlled rotations, up to
//! a global phase otherwise); the fused kernels (scalar and lanes, batches wider than the
//! lanes, parameter and input angles) agree with the textbook simulator to 1e-12; the
//! adjoint gradients with the reference adjoint, the parameter-shift rule and finite
//! differences; the spec and OpenQASM read them by name; and a small circuit of each gives
//! PennyLane's `default.qubit` values and gradients.

mod common_gates;

use num_complex::Complex64 as C64;
use proptest::prelude::*;
use qgail_core::noise::{self, NoiseModel, Simulation};
use qgail_core::quantum::batch::Kernel;
use qgail_core::quantum::spec::CircuitSpec;
use qgail_core::quantum::{
    adjoint_ref, batch, lower, qasm, shift, state, textbook, Angle, Axis, Circuit, Fixed1, Gate,
    Observable, Scale,
};
use rand::Rng as _;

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

/// A random circuit of mostly named gates on `n` qubits.
fn random_named_circuit(seed: u64, n: usize, gates: usize) -> Circuit {
    let mut rng = qgail_core::rng::rng(seed);
    let (np, ni) = (4, 2);
    let mut angle = |rng: &mut qgail_core::rng::Rng| match rng.random_range(0..4) {
        0 => Angle::Const(rng.random_range(-3.0..3.0)),
        1 => Angle::Input {
            input: rng.random_range(0..ni),
            scale: Scale::Fixed(rng.random_range(-2.0..2.0)),
        },
        2 => Angle::Input {
            input: rng.random_range(0..ni),
            scale: Scale::Param(rng.random_range(0..np)),
        },
        _ => Angle::Param(rng.random_range(0..np)),
    };
    let mut list = Vec::new();
    for _ in 0..gates {
        let q = rng.random_range(0..n);
        let r = (q + rng.random_range(1..n)) % n;
        list.push(if rng.random_range(0..5) == 0 {
            Gate::Rot {
                axis: Axis::Y,
                q,
                angle: angle(&mut rng),
            }
        } else {
            common_gates::random_named_gate(&mut rng, q, r, true, &mut angle)
        });
    }
    let obs = vec![
        Observable::parse("Z0 + 0.5*X1", n).unwrap(),
        Observable::parse(&format!("Y{} Z0 + -0.3*X0", n - 1), n).unwrap(),
    ];
    Circuit::from_gates(n, ni, np, list, obs, Vec::new()).unwrap()
}

fn values(c: &Circuit, seed: u64, b: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut rng = qgail_core::rng::stream(seed, 3);
    let p: Vec<f64> = (0..c.num_params())
        .map(|_| rng.random_range(-3.2..3.2))
        .collect();
    let x: Vec<f64> = (0..b * c.num_inputs())
        .map(|_| rng.random_range(-2.0..2.0))
        .collect();
    let cot: Vec<f64> = (0..b * c.num_outputs())
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    (p, x, cot)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Scalar and lane kernels (a batch wider than the 8 lanes) against the textbook
    /// simulator to 1e-12, and their VJP against the reference adjoint to 1e-10.
    #[test]
    fn kernels_agree_with_the_textbook_simulator(seed in any::<u64>(), n in 2usize..=5, b in 9usize..=19) {
        let c = random_named_circuit(seed, n, 14);
        let (p, x, cot) = values(&c, seed, b);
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
        let c = random_named_circuit(seed, n.max(2), 8);
        let b = 3;
        let (p, x, cot) = values(&c, seed, b);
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

/// Without noise the density-matrix simulator gives the state vector's expectations, and
/// an OpenQASM export parsed back gives the same (noisy) expectations.
#[test]
fn noisy_simulators_and_qasm_run_the_named_gates() {
    let base = random_named_circuit(5, 3, 16);
    let mut gates: Vec<Gate> = base
        .gates()
        .iter()
        .copied()
        .filter(|g| !matches!(g, Gate::Unitary2 { .. }))
        .collect();
    let obs = base.observables().to_vec();
    let c2 = Circuit::from_gates(3, 2, 4, gates.clone(), obs.clone(), Vec::new()).unwrap();
    let u = common_gates::random_unitary(&mut qgail_core::rng::rng(2), 4);
    gates.insert(
        3,
        Gate::Unitary2 {
            a: 2,
            b: 0,
            m: std::array::from_fn(|k| u[k]),
        },
    );
    let c = Circuit::from_gates(3, 2, 4, gates, obs, Vec::new()).unwrap();
    let (p, x, _) = values(&c2, 1, 1);
    let sim = Simulation::density_matrix();
    let dm = noise::expectations(&c, &p, &x, 1, &NoiseModel::ideal(), &sim).unwrap();
    for (a, w) in dm.iter().zip(state::expectations(&c, &p, &x)) {
        assert!((a - w).abs() < 1e-12, "{a} vs {w}");
    }
    assert!(qasm::to_qasm(&c, &p, &x)
        .unwrap_err()
        .to_string()
        .contains("two-qubit unitary"));
    let text = qasm::to_qasm(&c2, &p, &x).unwrap();
    let back = qasm::parse(&text).unwrap().circuit().unwrap();
    let model = NoiseModel::parse("depolarizing:0.05/0.1,amplitude-damping:0.02").unwrap();
    for m in [NoiseModel::ideal(), model] {
        let a = noise::expectations(&c2, &p, &x, 1, &m, &sim).unwrap();
        let b = noise::expectations(&back, &[], &[], 1, &m, &sim).unwrap();
        for (u, v) in a.iter().zip(&b) {
            assert!((u - v).abs() < 1e-12, "original {u} vs parsed {v}");
        }
    }
}

#[test]
fn qasm_reads_the_named_gates() {
    let text = "OPENQASM 2.0;\ninclude \"qelib1.inc\";\n// observable 0: Z0 + X1\nqreg q[2];\n\
        h q[0]; y q[1]; s q[0]; sdg q[1]; t q[0]; tdg q[1]; z q[0];\n\
        p(0.3) q[0]; u1(0.2) q[1]; u2(0.1, -0.4) q[0]; u3(1.1, 0.5, -0.7) q[1];\n\
        crx(0.9) q[0],q[1]; cry(-1.2) q[1],q[0]; crz(pi/3) q[0],q[1];\n\
        rxx(0.4) q[0],q[1]; ryy(2.2) q[1],q[0]; rzz(-0.6) q[0],q[1];\n";
    let prog = qasm::parse(text).unwrap();
    assert_eq!(prog.gates.len(), 17);
    assert_eq!(
        prog.gates[10],
        Gate::Euler {
            q: 1,
            angles: [Angle::Const(-0.7), Angle::Const(1.1), Angle::Const(0.5)]
        }
    );
    let c = prog.circuit().unwrap();
    let (c2, params) = prog.trainable_with(c.observables().to_vec()).unwrap();
    assert_eq!(params.len(), 14);
    let (mut a, mut b) = (vec![0.0], vec![0.0]);
    batch::forward(&c, &[], &[], 1, &mut a).unwrap();
    batch::forward(&c2, &params, &[], 1, &mut b).unwrap();
    assert!((a[0] - b[0]).abs() < 1e-12);
    assert!((a[0] - state::expectations(&c, &[], &[])[0]).abs() < 1e-12);
}

fn spec(gates: &str) -> Result<CircuitSpec, String> {
    CircuitSpec::parse(
        &format!("{{\"qubits\": 2, \"observables\": [\"Z0 Z1\"], \"params\": [0.1, 0.2, 0.3], \"gates\": [{gates}]}}"),
        true,
    )
}

#[test]
fn the_spec_names_every_gate_and_errors_name_the_field() {
    let all = r#"{"gate": "rot", "qubits": [0], "angles": [{"param": 0}, {"angle": 0.5}, {"param": 2}]},
        {"gate": "p", "qubits": [1], "param": 1}, {"gate": "phase", "qubits": [0], "angle": 0.1},
        {"gate": "y", "qubits": [0]}, {"gate": "z", "qubits": [1]}, {"gate": "s", "qubits": [0]},
        {"gate": "sdg", "qubits": [0]}, {"gate": "t", "qubits": [1]}, {"gate": "tdg", "qubits": [1]},
        {"gate": "crx", "qubits": [0, 1], "param": 0}, {"gate": "cry", "qubits": [1, 0], "angle": 0.4},
        {"gate": "crz", "qubits": [0, 1], "param": 2}, {"gate": "rxx", "qubits": [0, 1], "param": 1},
        {"gate": "ryy", "qubits": [0, 1], "angle": -0.3},
        {"gate": "unitary", "qubits": [1], "matrix": [[[0, 0], [1, 0]], [[1, 0], [0, 0]]]},
        {"gate": "unitary", "qubits": [0, 1], "matrix": [[[1, 0], [0, 0], [0, 0], [0, 0]], [[0, 0], [1, 0], [0, 0], [0, 0]], [[0, 0], [0, 0], [0, 0], [1, 0]], [[0, 0], [0, 0], [1, 0], [0, 0]]]}"#;
    let l = spec(all).unwrap().build().unwrap();
    assert_eq!(l.circuit.gates().len(), 16);
    assert_eq!(l.circuit.num_params(), 3);
    let err = |g: &str| match spec(g) {
        Ok(s) => s.build().err().map(|e| e.to_string()).unwrap_or_default(),
        Err(e) => e,
    };
    assert!(err(r#"{"gate": "rot", "qubits": [0], "param": 0}"#)
        .contains("gates[0]: `rot` takes `angles`"));
    assert!(
        err(r#"{"gate": "rot", "qubits": [0], "angles": [{"param": 0}, {}, {"param": 1}]}"#)
            .contains("gates[0]: angles: give exactly one")
    );
    assert!(err(r#"{"gate": "s", "qubits": [0], "angle": 1}"#).contains("`s` has no angle"));
    assert!(err(r#"{"gate": "crx", "qubits": [0], "param": 0}"#).contains("`crx` takes 2 qubit(s)"));
    assert!(err(r#"{"gate": "unitary", "qubits": [0]}"#).contains("`unitary` needs `matrix`"));
    assert!(
        err(r#"{"gate": "unitary", "qubits": [0], "matrix": [[[1, 0]]]}"#)
            .contains("must be 2 rows of 2")
    );
    assert!(err(
        r#"{"gate": "unitary", "qubits": [0], "matrix": [[[1, 0], [1, 0]], [[0, 0], [1, 0]]]}"#
    )
    .contains("gate 0 (unitary): the matrix is not unitary"));
    assert!(
        err(r#"{"gate": "crz", "qubits": [1, 1], "param": 0}"#).contains("acts twice on qubit 1")
    );
}

// The PennyLane numbers below come from this script (PennyLane 0.45.1, default.qubit,
// diff_method="backprop"):
//
// # Records default.qubit's values and gradients for the known-values test of the named gates.
// import numpy as np
// import pennylane as qml
// from pennylane import numpy as pnp
//
// dev = qml.device("default.qubit", wires=2)
// H = qml.Hamiltonian([0.7, 1.0, -0.4], [qml.PauliZ(0), qml.PauliX(1), qml.PauliY(0) @ qml.PauliY(1)])
// U1 = qml.matrix(qml.Rot(0.3, -1.1, 0.8, wires=0)) * np.exp(0.2j)
// U2 = qml.matrix(lambda: (qml.RY(0.4, 0), qml.RZ(-0.7, 1), qml.CNOT([0, 1]), qml.CRX(1.3, [1, 0]),
//                          qml.RX(0.5, 1)), wire_order=[0, 1])()
// GATES = [
//     ("Rot", 3, lambda w: qml.Rot(w[0], w[1], w[2], wires=1)),
//     ("PhaseShift", 1, lambda w: qml.PhaseShift(w[0], wires=0)),
//     ("PauliY", 0, lambda w: qml.PauliY(0)),
//     ("PauliZ", 0, lambda w: qml.PauliZ(1)),
//     ("S", 0, lambda w: qml.S(0)),
//     ("T", 0, lambda w: qml.T(1)),
//     ("Sdg", 0, lambda w: qml.adjoint(qml.S(1))),
//     ("Tdg", 0, lambda w: qml.adjoint(qml.T(0))),
//     ("CRX", 1, lambda w: qml.CRX(w[0], wires=[0, 1])),
//     ("CRY", 1, lambda w: qml.CRY(w[0], wires=[1, 0])),
//     ("CRZ", 1, lambda w: qml.CRZ(w[0], wires=[0, 1])),
//     ("IsingXX", 1, lambda w: qml.IsingXX(w[0], wires=[0, 1])),
//     ("IsingYY", 1, lambda w: qml.IsingYY(w[0], wires=[1, 0])),
//     ("QubitUnitary1", 0, lambda w: qml.QubitUnitary(U1, wires=1)),
//     ("QubitUnitary2", 0, lambda w: qml.QubitUnitary(U2, wires=[1, 0])),
// ]
// ANGLES = [0.83, -1.27, 2.41]
// for name, k, gate in GATES:
//     @qml.qnode(dev, diff_method="backprop")
//     def f(p):
//         qml.RY(p[0], wires=0)
//         qml.RX(p[1], wires=1)
//         qml.Hadamard(wires=1)
//         gate(p[2:])
//         qml.RX(0.25, wires=0)
//         qml.CNOT(wires=[0, 1])
//         return qml.expval(H)
//     p = pnp.array([0.4, -0.9] + ANGLES[:k], requires_grad=True)
//     v = f(p)
//     g = qml.grad(f)(p)
//     print(f'    ("{name}", {float(v)!r}, &[{", ".join(repr(float(x)) for x in g)}]),')
// print("U1", [[(float(z.real), float(z.imag)) for z in row] for row in U1])
// print("U2", [[(float(z.real), float(z.imag)) for z in row] for row in U2])
// print(qml.__version__)

/// `(gate, ⟨H⟩, ∂⟨H⟩/∂p)` of the circuit of the script above, from PennyLane.
const PENNYLANE: &[(&str, f64, &[f64])] = &[
    (
        "Rot",
        0.5999080438162704,
        &[
            0.08690210894479589,
            -0.6714338993918182,
            -0.6714338993918183,
            -0.7549987532402006,
            -0.24949262636278222,
        ],
    ),
    (
        "PhaseShift",
        1.296075670936169,
        &[-0.14640975651403088, 0.7833269096274832, 0.045513990946325],
    ),
    (
        "PauliY",
        -0.0030892384991199028,
        &[0.26411858837337343, 0.783326909627483],
    ),
    (
        "PauliZ",
        0.0030892384991199097,
        &[-0.2641185883733735, -0.7833269096274831],
    ),
    (
        "S",
        1.3137497228258936,
        &[-0.10460669273151943, 0.7833269096274833],
    ),
    (
        "T",
        1.618139600270621,
        &[-0.2641185883733735, 0.11435114586615402],
    ),
    (
        "Sdg",
        -0.15862770285769917,
        &[-0.2641185883733735, 0.621609968270664],
    ),
    (
        "Tdg",
        1.1986215063744246,
        &[-0.3769105314616494, 0.7833269096274831],
    ),
    (
        "CRX",
        1.1802108373857154,
        &[
            -0.42045585852166345,
            0.8010666752792575,
            -0.07501138171724463,
        ],
    ),
    (
        "CRY",
        0.88392741837226,
        &[-0.3343108284411921, 0.7168352392827334, -0.5117771729721126],
    ),
    (
        "CRZ",
        1.2611473807295668,
        &[
            -0.19091942163313683,
            0.7551699952418067,
            0.0027606094227164042,
        ],
    ),
    (
        "IsingXX",
        0.7388187368385817,
        &[-0.1473118831427496, 0.8746046126038799, -0.7393612351441712],
    ),
    (
        "IsingYY",
        0.9937753569089642,
        &[
            0.18285483373291225,
            0.40749569538853453,
            -0.7800647841283311,
        ],
    ),
    (
        "QubitUnitary1",
        1.405148254881946,
        &[0.006874199460664254, -0.3352350304729668],
    ),
    (
        "QubitUnitary2",
        -0.29851074489586293,
        &[0.4518738381931063, 0.013260828212703135],
    ),
];

/// `U1` of the script, row-major `(re, im)`.
const U1: [(f64, f64); 4] = [
    (0.800838273055953, -0.29232878941621115),
    (0.5220340059996191, -0.026123473490347247),
    (-0.4706522007273623, -0.22735092970494306),
    (0.6237827032329144, 0.5811137581061271),
];

/// `U2` of the script (wire 0 the high bit).
const U2: [(f64, f64); 16] = [
    (0.8640846332414978, 0.3154155130782434),
    (-0.06618898454235106, -0.1813255279511793),
    (-0.3186673069984829, -0.11632264742532102),
    (0.013417171406862955, 0.036756504209612344),
    (0.12308886313761017, -0.3372034372132827),
    (0.7101283137687961, -0.25921706951149115),
    (0.1802039878938516, -0.4936710159505935),
    (-0.1439501356997864, 0.052545901365128385),
    (0.013417171406862955, -0.036756504209612344),
    (0.042978378951037094, -0.01568833297874868),
    (0.06618898454235106, -0.1813255279511793),
    (0.9199695456353434, -0.33581509853309893),
    (0.1439501356997864, 0.052545901365128385),
    (-0.21391192525249936, -0.5860143202022434),
    (0.7101283137687961, 0.25921706951149115),
    (-0.04319761238918049, -0.1183403843835482),
];

fn m2(v: &[(f64, f64)]) -> Vec<C64> {
    v.iter().map(|&(re, im)| C64::new(re, im)).collect()
}

/// The script's gate `name` with its angles from parameters 2, 3, 4.
fn pennylane_gate(name: &str) -> Gate {
    let p = |k: usize| Angle::Param(2 + k);
    let u1 = m2(&U1);
    let u2 = m2(&U2);
    match name {
        "Rot" => Gate::Euler {
            q: 1,
            angles: [p(0), p(1), p(2)],
        },
        "PhaseShift" => Gate::Phase(0, p(0)),
        "PauliY" => Gate::Fixed(Fixed1::Y, 0),
        "PauliZ" => Gate::Fixed(Fixed1::Z, 1),
        "S" => Gate::Fixed(Fixed1::S, 0),
        "T" => Gate::Fixed(Fixed1::T, 1),
        "Sdg" => Gate::Fixed(Fixed1::Sdg, 1),
        "Tdg" => Gate::Fixed(Fixed1::Tdg, 0),
        "CRX" | "CRY" | "CRZ" => {
            let axis = [Axis::X, Axis::Y, Axis::Z][(name.as_bytes()[2] - b'X') as usize];
            let (c, t) = if name == "CRY" { (1, 0) } else { (0, 1) };
            Gate::Controlled {
                axis,
                c,
                t,
                angle: p(0),
            }
        }
        "IsingXX" => Gate::Ising {
            axis: Axis::X,
            a: 0,
            b: 1,
            angle: p(0),
        },
        "IsingYY" => Gate::Ising {
            axis: Axis::Y,
            a: 1,
            b: 0,
            angle: p(0),
        },
        "QubitUnitary1" => Gate::Unitary1 {
            q: 1,
            m: [u1[0], u1[1], u1[2], u1[3]],
        },
        _ => Gate::Unitary2 {
            a: 1,
            b: 0,
            m: std::array::from_fn(|k| u2[k]),
        },
    }
}

/// Each gate in the script's circuit gives PennyLane's value and gradient to 1e-10 on
/// every kernel (and the same circuit with broadcast angles as inputs).
#[test]
fn pennylane_values_and_gradients() {
    let angles = [0.83, -1.27, 2.41];
    for &(name, value, grad) in PENNYLANE {
        let g = pennylane_gate(name);
        let np = grad.len();
        let gates = vec![
            Gate::Rot {
                axis: Axis::Y,
                q: 0,
                angle: Angle::Param(0),
            },
            Gate::Rot {
                axis: Axis::X,
                q: 1,
                angle: Angle::Param(1),
            },
            Gate::H(1),
            g,
            Gate::Rot {
                axis: Axis::X,
                q: 0,
                angle: Angle::Const(0.25),
            },
            Gate::Cnot(0, 1),
        ];
        let obs = vec![Observable::parse("0.7*Z0 + X1 + -0.4*Y0 Y1", 2).unwrap()];
        let c = Circuit::from_gates(2, 0, np, gates.clone(), obs.clone(), Vec::new()).unwrap();
        let mut p = vec![0.4, -0.9];
        p.extend_from_slice(&angles[..np - 2]);
        assert!(
            (state::expectations(&c, &p, &[])[0] - value).abs() < 1e-10,
            "{name} textbook"
        );
        for kernel in [Kernel::Scalar, Kernel::Lanes] {
            let v = batch::vjp_with(kernel, &c, &p, &[], 1, &[1.0]).unwrap();
            assert!(
                (v.out[0] - value).abs() < 1e-10,
                "{name} {kernel:?}: {} vs {value}",
                v.out[0]
            );
            for (j, (a, w)) in v.dparams.iter().zip(grad).enumerate() {
                assert!(
                    (a - w).abs() < 1e-10,
                    "{name} {kernel:?} ∂/∂p{j}: {a} vs {w}"
                );
            }
        }
        if np == 2 {
            continue;
        }
        // The gate's angles as encoded inputs (PennyLane's broadcast angles): a batch of
        // 9 copies of the same row has the same value and input gradients.
        let as_inputs: Vec<Gate> = gates
            .iter()
            .map(|g| match *g {
                Gate::Euler { q, .. } => Gate::Euler {
                    q,
                    angles: [0, 1, 2].map(|i| Angle::Input {
                        input: i,
                        scale: Scale::Fixed(1.0),
                    }),
                },
                _ if g.angle() == Some(Angle::Param(2)) => {
                    let mut h = *g;
                    set_angle(
                        &mut h,
                        Angle::Input {
                            input: 0,
                            scale: Scale::Param(2),
                        },
                    );
                    h
                }
                other => other,
            })
            .collect();
        let ni = np - 2;
        let c = Circuit::from_gates(2, ni, 3, as_inputs, obs, Vec::new()).unwrap();
        let b = 9;
        let x: Vec<f64> = (0..b).flat_map(|_| angles[..ni].to_vec()).collect();
        let params = [0.4, -0.9, 1.0];
        let v = batch::vjp(&c, &params, &x, b, &vec![1.0; b]).unwrap();
        for i in 0..b {
            assert!((v.out[i] - value).abs() < 1e-10, "{name} inputs: row {i}");
            for j in 0..ni {
                let (a, w) = (v.dinputs[i * ni + j], grad[2 + j]);
                assert!((a - w).abs() < 1e-10, "{name} input {j}: {a} vs {w}");
            }
        }
        for (j, (d, g)) in v.dparams.iter().zip(&grad[..2]).enumerate() {
            assert!((d - b as f64 * g).abs() < 1e-9, "{name} param {j}");
        }
    }
}

fn set_angle(g: &mut Gate, a: Angle) {
    match g {
        Gate::Phase(_, angle) | Gate::Controlled { angle, .. } | Gate::Ising { angle, .. } => {
            *angle = a
        }
        _ => unreachable!(),
    }
}
