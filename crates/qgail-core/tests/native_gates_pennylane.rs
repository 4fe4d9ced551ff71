//! The named gates against PennyLane's `default.qubit`: a small circuit around each gate
//! gives PennyLane's expectation value and gradient (recorded by the script below).

use num_complex::Complex64 as C64;
use qgail_core::quantum::batch::Kernel;
use qgail_core::quantum::{batch, state, Angle, Axis, Circuit, Fixed1, Gate, Observable, Scale};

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
