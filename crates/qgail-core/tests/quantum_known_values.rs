//! Known values from an independent simulator (PennyLane 0.4x, default.qubit, backprop).
//! The snippet that produced them (run in a throwaway venv):
//!
//! ```python
//! import pennylane as qml
//! from pennylane import numpy as np
//! n, L = 4, 3
//! dev = qml.device("default.qubit", wires=n)
//! var = np.array([[[0.1*(l*12+i*3+k+1) for k in range(3)] for i in range(n)] for l in range(L)], requires_grad=True)
//! lam = np.array([[[1.0 + 0.05*(l*8+i*2+k) for k in range(2)] for i in range(n)] for l in range(L-1)], requires_grad=True)
//! s = np.array([0.3, -0.7, 1.1, 0.25], requires_grad=True)
//! @qml.qnode(dev, diff_method="backprop")
//! def peer(var, lam, s):
//!     for l in range(L):
//!         for i in range(n):
//!             qml.RX(var[l,i,0], wires=i); qml.RY(var[l,i,1], wires=i); qml.RZ(var[l,i,2], wires=i)
//!         for i in range(n):
//!             qml.CZ(wires=[i,(i+1)%n])
//!         if l < L-1:
//!             for i in range(n):
//!                 qml.RY(lam[l,i,0]*s[i], wires=i); qml.RZ(lam[l,i,1]*s[i], wires=i)
//!     return qml.expval(qml.PauliZ(0) @ qml.PauliZ(1) @ qml.PauliZ(2) @ qml.PauliZ(3))
//! print("peer", repr(float(peer(var, lam, s))))
//! g = qml.grad(peer, argnums=[0,1,2])(var, lam, s)
//! print("dvar", [float(x) for x in g[0].flatten()])
//! print("dlam", [float(x) for x in g[1].flatten()])
//! print("ds", [float(x) for x in g[2].flatten()])
//! dev3 = qml.device("default.qubit", wires=3)
//! @qml.qnode(dev3)
//! def mixed(t):
//!     qml.Hadamard(0); qml.PauliX(1); qml.RX(t[0], wires=2); qml.CNOT(wires=[0,1]); qml.RY(t[1], wires=1)
//!     qml.IsingZZ(t[2], wires=[1,2]); qml.RZ(t[3], wires=0); qml.CZ(wires=[0,2]); qml.RX(t[4], wires=1)
//!     return [qml.expval(qml.PauliX(0) @ qml.PauliY(1)), qml.expval(qml.PauliZ(2)),
//!             qml.expval(0.5*qml.PauliY(0) @ qml.PauliZ(1) + qml.PauliX(2))]
//! t = np.array([0.4, -1.2, 0.9, 2.1, -0.3])
//! print("mixed", [float(x) for x in mixed(t)])
//! ```

use qgail_core::quantum::{
    batch, state, Angle, AnsatzConfig, Axis, Circuit, Gate, GradMethod, Observable, Vjp,
};

const PEER: f64 = -0.06911511108133057;
const DVAR: [f64; 36] = [
    -0.1124219932854042,
    -0.04821435928932197,
    0.017593659607040193,
    0.24371206297638698,
    0.07300095772924768,
    -0.08975580691315038,
    0.06666782898764369,
    0.060459221864694754,
    -0.012345411006163168,
    0.1807677792819008,
    -0.0007363015266495486,
    -0.16162172386678825,
    -0.47709310095770663,
    -0.11932153172015954,
    0.49226723402570444,
    0.16069769327220174,
    0.053468240103482605,
    -0.16657850136354407,
    -0.06178201389368376,
    -0.040239206542195594,
    0.0676182511439472,
    -0.08582881422833044,
    0.09746230306164932,
    -0.013635347086320294,
    0.20650525376677178,
    -0.4937744533993277,
    -1.9108772576275654e-17,
    -0.04268542072160188,
    0.20421944877704004,
    -1.3092085666981898e-17,
    -0.20133537804412566,
    -0.02381077591089569,
    2.5211126126340357e-17,
    -0.3113544215055083,
    -0.08262090117979794,
    -1.491714710239246e-17,
];
const DLAM: [f64; 16] = [
    0.07100151244702961,
    0.04493398119067077,
    -0.10750464532641105,
    0.038557217446049986,
    0.06387855591296739,
    0.05166228113193669,
    0.015798832622494194,
    -0.036843370109751486,
    0.06128830238251627,
    0.11851158583868597,
    0.08816160838178584,
    0.05482491882250539,
    0.2087008792705514,
    0.014028015845579516,
    0.05781605518780336,
    0.0229108922591578,
];
const DS: [f64; 4] = [
    1.2527587183295046,
    -0.20472389564495347,
    0.4529997740805183,
    0.43672515213547924,
];

#[test]
fn peer_circuit_matches_pennylane() {
    let c = AnsatzConfig::new(4, 3, "Z0 Z1 Z2 Z3").build().unwrap();
    assert_eq!(c.num_params(), 52);
    let mut p: Vec<f64> = (0..36).map(|j| 0.1 * (j + 1) as f64).collect();
    p.extend((0..16).map(|j| 1.0 + 0.05 * j as f64));
    let s = [0.3, -0.7, 1.1, 0.25];
    for m in [GradMethod::Adjoint, GradMethod::ParamShift] {
        let Vjp {
            out: h,
            dparams: dp,
            dinputs: dx,
        } = m.vjp(&c, &p, &s, 1, &[1.0]).unwrap();
        assert!((h[0] - PEER).abs() < 1e-13, "{}", h[0]);
        for (a, w) in dp.iter().zip(DVAR.iter().chain(&DLAM)) {
            assert!((a - w).abs() < 1e-12, "{m:?}: {a} vs {w}");
        }
        for (a, w) in dx.iter().zip(&DS) {
            assert!((a - w).abs() < 1e-12, "{m:?}: {a} vs {w}");
        }
    }
}

#[test]
fn every_gate_kind_matches_pennylane() {
    let t = [0.4, -1.2, 0.9, 2.1, -0.3];
    let r = |axis, q, i: usize| Gate::Rot {
        axis,
        q,
        angle: Angle::Param(i),
    };
    let gates = vec![
        Gate::H(0),
        Gate::X(1),
        r(Axis::X, 2, 0),
        Gate::Cnot(0, 1),
        r(Axis::Y, 1, 1),
        Gate::Rzz(1, 2, Angle::Param(2)),
        r(Axis::Z, 0, 3),
        Gate::Cz(0, 2),
        r(Axis::X, 1, 4),
    ];
    let obs = ["X0 Y1", "Z2", "0.5*Y0 Z1 + X2"]
        .iter()
        .map(|o| Observable::parse(o, 3).unwrap())
        .collect();
    let c = Circuit::from_gates(3, 0, 5, gates, obs, Vec::new()).unwrap();
    let want = [-0.7371227063897667, 0.921060994002885, 0.24994008109772964];
    let reference = state::expectations(&c, &t, &[]);
    let mut fast = [0.0; 3];
    batch::forward(&c, &t, &[], 1, &mut fast).unwrap();
    for ((a, b), w) in reference.iter().zip(&fast).zip(&want) {
        assert!(
            (a - w).abs() < 1e-14 && (b - w).abs() < 1e-14,
            "{a} {b} vs {w}"
        );
    }
}
