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
fn bench_prints_json_for_the_circuit_asked_for() {
    let run = |extra: &[&str]| {
        let mut args = vec![
            "bench",
            "circuit",
            "--batch",
            "20",
            "--reps",
            "1",
            "--threads",
            "1",
            "--json",
        ];
        args.extend_from_slice(extra);
        let (ok, out, err) = qgail(&args);
        assert!(ok, "{err}");
        serde_json::from_str::<serde_json::Value>(&out).unwrap()
    };
    let v = run(&[]);
    assert_eq!(
        (v["qubits"].as_u64(), v["layers"].as_u64()),
        (Some(4), Some(3))
    );
    assert_eq!(
        (v["kernel"].as_str(), v["num_params"].as_u64()),
        (Some("lanes"), Some(52))
    );
    let flops = v["forward_vjp_flops_per_sample"].as_f64().unwrap();
    let rate = v["forward_vjp_samples_per_s"].as_f64().unwrap();
    let g = v["forward_vjp_gflops"].as_f64().unwrap();
    assert!((g - rate * flops * 1e-9).abs() <= 1e-9 * g, "{v}");
    // The sensor's circuit: 8 qubits, one encode-first layer, Z0…Z7, λ frozen: 24
    // parameters, and a product state.
    let v = run(&["--preset", "sensor"]);
    assert_eq!(
        (v["qubits"].as_u64(), v["num_params"].as_u64()),
        (Some(8), Some(24))
    );
    assert_eq!(v["kernel"].as_str(), Some("product"));
    assert_eq!(v["observables"].as_array().unwrap().len(), 8);
    let v = run(&["--preset", "sensor", "--layers", "2", "--kernel", "scalar"]);
    assert_eq!(
        (v["kernel"].as_str(), v["convention"].as_str()),
        (Some("scalar"), Some("encode-first"))
    );
}

#[cfg(target_os = "linux")]
#[test]
fn bench_scaling_reports_every_configuration_or_says_why_not() {
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let (ok, out, err) = qgail(&[
        "bench",
        "circuit",
        "--batch",
        "64",
        "--reps",
        "2",
        "--scaling",
        "--json",
    ]);
    if cpus < 2 {
        assert!(
            !ok && err.contains("--scaling needs between 2 threads"),
            "{err}"
        );
        return;
    }
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        (v["rounds"].as_u64(), v["batch"].as_u64()),
        (Some(2), Some(64))
    );
    let t = v["threads"].as_u64().unwrap() as usize;
    assert_eq!(v["one_thread_samples_per_s"].as_array().unwrap().len(), t);
    for key in [
        "all_threads_samples_per_s",
        "independent_samples_per_s",
        "ratio_to_mean_core",
        "ceiling",
        "of_ceiling",
    ] {
        let x = v[key].as_f64().unwrap_or(f64::NAN);
        assert!(x.is_finite() && x > 0.0, "{key}: {v}");
    }
    let (ok, _, err) = qgail(&["bench", "circuit", "--scaling", "--threads", "1"]);
    assert!(!ok && err.contains("--threads 1: --scaling needs"), "{err}");
}

#[test]
fn sizes_are_checked_before_anything_is_allocated() {
    for (args, want) in [
        (
            vec!["bench", "circuit", "--batch", "100000000000"],
            "--batch = 100000000000 would allocate",
        ),
        (
            vec!["bench", "circuit", "--threads", "100000"],
            "--threads = 100000 is over the limit of 1024 threads",
        ),
        (vec!["bench", "circuit", "--reps", "0"], "--reps 0"),
        (
            vec![
                "circuit",
                "eval",
                "x.toml",
                "--method",
                "shots:100000000000",
            ],
            "limit of 100000000 shots",
        ),
    ] {
        let (ok, _, err) = qgail(&args);
        assert!(
            !ok && err.contains(want) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
        assert!(
            err.lines().filter(|l| !l.trim().is_empty()).count() <= 2,
            "{err}"
        );
    }
}
