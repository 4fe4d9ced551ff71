//! The named gates outside the state-vector kernels: without noise the density-matrix
//! simulator gives the state vector's expectations, an OpenQASM export read back gives the
//! same, OpenQASM and the circuit spec read every gate by name, and a bad gate in the spec
//! is one error naming its field.

mod common_gates;

use qgail_core::noise::{self, NoiseModel, Simulation};
use qgail_core::quantum::spec::CircuitSpec;
use qgail_core::quantum::{batch, qasm, state, Angle, Circuit, Gate};

/// Without noise the density-matrix simulator gives the state vector's expectations, and
/// an OpenQASM export parsed back gives the same (noisy) expectations.
#[test]
fn noisy_simulators_and_qasm_run_the_named_gates() {
    let base = common_gates::random_named_circuit(5, 3, 16);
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
    let (p, x, _) = common_gates::values(&c2, 1, 1);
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
