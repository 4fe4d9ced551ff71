//! Smoke tests of `qgail circuit eval` and `qgail bench circuit`, and bad specs giving one
//! clear error line.

use std::process::Command;

fn qgail(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_qgail"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

fn spec_file(dir: &tempfile::TempDir, name: &str, text: &str) -> String {
    let p = dir.path().join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

#[test]
fn eval_adjoint_and_param_shift_agree_and_qasm_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let qasm = dir.path().join("c.qasm");
    let spec = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/circuits/cartpole.toml"
    );
    let (ok, a, err) = qgail(&["circuit", "eval", spec, "--qasm", qasm.to_str().unwrap()]);
    assert!(ok, "{err}");
    let (ok, b, err) = qgail(&["circuit", "eval", spec, "--method", "param-shift"]);
    assert!(ok, "{err}");
    let (a, b): (serde_json::Value, serde_json::Value) = (
        serde_json::from_str(&a).unwrap(),
        serde_json::from_str(&b).unwrap(),
    );
    assert_eq!(a["num_params"], 52);
    let ga = a["samples"][1]["grad_params"][0].as_array().unwrap();
    let gb = b["samples"][1]["grad_params"][0].as_array().unwrap();
    assert_eq!(ga.len(), 52);
    for (x, y) in ga.iter().zip(gb) {
        assert!((x.as_f64().unwrap() - y.as_f64().unwrap()).abs() < 1e-12);
    }
    let text = std::fs::read_to_string(qasm).unwrap();
    assert!(text.starts_with("OPENQASM 2.0;\ninclude \"qelib1.inc\";"));
    assert_eq!(text.matches("cz q[").count(), 12);
    for ex in ["gates.toml", "sensor_zz.json"] {
        let (ok, _, err) = qgail(&[
            "circuit",
            "eval",
            &format!("{}/examples/circuits/{ex}", env!("CARGO_MANIFEST_DIR")),
        ]);
        assert!(ok, "{ex}: {err}");
    }
}

#[test]
fn bad_specs_give_one_error_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            "params.toml",
            "qubits = 2\nlayers = 2\nobservables = [\"Z0\"]\nparams = [0.1, 0.2]\ninputs = [[0.0, 0.0]]\n",
            "wrong parameter count",
        ),
        (
            "gate.toml",
            "qubits = 1\nobservables = [\"Z0\"]\ninputs = [[0.0]]\n[[gates]]\ngate = \"foo\"\nqubits = [0]\n",
            "unknown gate `foo`",
        ),
        (
            "big.toml",
            "qubits = 40\nlayers = 2\nobservables = [\"Z0\"]\ninputs = [[0.0]]\n",
            "16 TiB",
        ),
        (
            "nan.toml",
            "qubits = 2\nlayers = 2\nobservables = [\"Z0\"]\ninputs = [[nan, 0.0]]\n",
            "input 0 of sample 0 is not a finite number",
        ),
        (
            "field.json",
            "{\"qubits\": 2, \"layerz\": 2, \"observables\": [\"Z0\"]}",
            "unknown field `layerz`",
        ),
        (
            "obs.toml",
            "qubits = 2\nlayers = 2\nobservables = [\"Q1\"]\ninputs = [[0.0, 0.0]]\n",
            "unknown Pauli",
        ),
    ];
    for (name, text, want) in cases {
        let path = spec_file(&dir, name, text);
        let (ok, _, err) = qgail(&["circuit", "eval", &path]);
        assert!(!ok, "{name} should fail");
        assert_eq!(err.trim_end().lines().count(), 1, "{name}: {err}");
        assert!(
            err.contains(want) && !err.contains("panicked"),
            "{name}: {err}"
        );
    }
}

#[test]
fn bench_prints_json() {
    let (ok, out, err) = qgail(&[
        "bench",
        "circuit",
        "--batch",
        "64",
        "--reps",
        "1",
        "--threads",
        "1",
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["forward_samples_per_s"].as_f64().unwrap() > 0.0);
    assert!(v["forward_vjp_samples_per_s"].as_f64().unwrap() > 0.0);
}
