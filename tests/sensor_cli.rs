//! Smoke runs of `qgail sensor grape` / `qgail sensor qfi` and their error lines.

use std::process::Command;

fn qgail(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_qgail"))
        .args(args)
        .output()
        .expect("run qgail")
}

/// `qgail sensor qfi --json` of a controls CSV (T = 5).
fn replay(noise: &str, csv: &str) -> serde_json::Value {
    let o = qgail(&[
        "sensor",
        "qfi",
        "--noise",
        noise,
        "--time",
        "5",
        "--controls",
        csv,
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn grape_then_qfi_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("controls.csv");
    let o = qgail(&[
        "sensor",
        "grape",
        "--noise",
        "emission",
        "--restarts",
        "2",
        "--max-iter",
        "40",
        "--seed",
        "3",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let f = v["qfi"].as_f64().unwrap();
    assert!(f > 16.0 && (v["no_control_qfi"].as_f64().unwrap() - 15.1633).abs() < 1e-4);
    assert_eq!(v["noiseless_limit"].as_f64().unwrap(), 25.0);
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(text.lines().count(), 51);
    assert_eq!(text.lines().next().unwrap(), "mu_x,mu_y");
    let q = replay("emission", out.to_str().unwrap());
    assert!((q["qfi"].as_f64().unwrap() - f).abs() < 1e-12);
    assert_eq!(q["clipped"].as_u64().unwrap(), 0);
    // Text output names every figure.
    let o = qgail(&[
        "sensor",
        "qfi",
        "--noise",
        "emission",
        "--controls",
        out.to_str().unwrap(),
    ]);
    let s = String::from_utf8(o.stdout).unwrap();
    for key in ["QFI", "no-control QFI", "noiseless limit", "QCRB"] {
        assert!(s.contains(key), "{s}");
    }
}

#[test]
fn malformed_controls_give_one_clear_line() {
    let dir = tempfile::tempdir().unwrap();
    let good: String = (0..50).map(|_| "0.1,0.2,0.3\n").collect();
    let cases = [
        (
            "columns.csv",
            format!("mu_x,mu_y,mu_z\n{}0.1,0.2\n", &good[..good.len() - 12]),
            "expected 3 columns",
        ),
        (
            "nan.csv",
            good.replacen("0.2", "NaN", 1),
            "`NaN` is not finite",
        ),
        (
            "rows.csv",
            good[..good.len() - 12].to_string(),
            "expected 50 rows",
        ),
        (
            "text.csv",
            good.replacen("0.3", "abc", 1),
            "`abc` is not a number",
        ),
    ];
    for (name, body, needle) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, body).unwrap();
        let o = qgail(&[
            "sensor",
            "qfi",
            "--noise",
            "dephasing",
            "--controls",
            path.to_str().unwrap(),
        ]);
        assert!(!o.status.success());
        let err = String::from_utf8(o.stderr).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains(needle) && err.contains(name), "{err}");
    }
    let o = qgail(&[
        "sensor",
        "qfi",
        "--noise",
        "dephasing",
        "--controls",
        "/nonexistent.csv",
    ]);
    assert_eq!(
        String::from_utf8(o.stderr)
            .unwrap()
            .trim_end()
            .lines()
            .count(),
        1
    );
    let o = qgail(&[
        "sensor",
        "grape",
        "--noise",
        "dephasing",
        "--bound=-1",
        "--out",
        "/tmp/x.csv",
    ]);
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(!o.status.success() && err.contains("--bound"), "{err}");
    let o = qgail(&[
        "sensor",
        "grape",
        "--noise",
        "dephasing",
        "--time",
        "5.05",
        "--out",
        "/tmp/x.csv",
    ]);
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(!o.status.success() && err.contains("whole number"), "{err}");
}

#[test]
fn expert_reward_options_and_eval_controls_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_string_lossy().to_string();
    // A GRAPE expert recorded with a 10× final-step factor: same controls, larger return.
    let summary = |extra: &[&str], out: &str| {
        let mut args = vec!["expert", "--env", "sensor-dephasing", "--algo", "grape"];
        args.extend(["--episodes", "2", "--quiet", "--out", out]);
        args.extend(extra);
        let o = qgail(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let json = std::fs::read_to_string(out.replace(".npz", ".json")).unwrap();
        serde_json::from_str::<serde_json::Value>(&json).unwrap()
    };
    let base = summary(&[], &p("e.npz"));
    let big = summary(&["--env-set", "final_factor=100"], &p("big.npz"));
    assert_eq!(big["env_set"][0], "final_factor=100");
    let (rb, rbig) = (
        base["mean_return"].as_f64().unwrap(),
        big["mean_return"].as_f64().unwrap(),
    );
    assert!(rbig > rb + 1.0, "{rb} {rbig}");
    let o = qgail(&[
        "expert",
        "--env",
        "sensor-dephasing",
        "--algo",
        "grape",
        "--out",
        &p("x.npz"),
        "--env-set",
        "C=3",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("unknown --env-set key `C`"),
        "{err}"
    );

    // Two QGAIL iterations, then the evaluated controls reproduce the evaluated QFI.
    let mut args: Vec<String> = ["train", "--config", "configs/sensor_dephasing_qgail.toml"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    args.extend(["--quiet".into(), "--out-dir".into(), p("runs")]);
    for s in [
        format!("expert={}", p("e.npz")),
        "expert_episodes=0".into(),
        "iterations=2".into(),
        "num_envs=2".into(),
        "steps_per_iter=100".into(),
        "eval_every=1".into(),
        "final_eval_episodes=1".into(),
        "ppo.epochs=1".into(),
        "ppo.minibatch_size=50".into(),
        "disc.batch_size=32".into(),
    ] {
        args.extend(["--set".into(), s]);
    }
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = Command::new(env!("CARGO_BIN_EXE_qgail"))
        .args(&refs)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = std::fs::read_dir(p("runs"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let csv = p("c.csv");
    let o = qgail(&[
        "eval",
        "--run",
        run.to_str().unwrap(),
        "--episodes",
        "1",
        "--controls",
        &csv,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let line = String::from_utf8_lossy(&o.stdout).to_string();
    let evaluated: f64 = line
        .rsplit("mean final QFI ")
        .next()
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 51, "{text}");
    assert_eq!(text.lines().next().unwrap(), "u0,u1,u2");
    let replayed = replay("dephasing", &csv)["qfi"].as_f64().unwrap();
    assert!(
        (replayed - evaluated).abs() < 1e-3,
        "{replayed} vs {evaluated}"
    );
}

/// `qgail sensor grape ARGS --json` (controls to `out`).
fn grape_json(args: &[&str], out: &std::path::Path) -> serde_json::Value {
    let mut all = vec!["sensor", "grape", "--json", "--out", out.to_str().unwrap()];
    all.extend(args);
    let o = qgail(&all);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn one_qubit_is_todays_sensor_to_the_last_digit() {
    // The paper's GRAPE optima (docs/rl-experts.md): 15.2186 dephasing, 16.1768 emission.
    let dir = tempfile::tempdir().unwrap();
    for (noise, want) in [("dephasing", 15.2186), ("emission", 16.1768)] {
        let (a, b) = (dir.path().join("a.csv"), dir.path().join("b.csv"));
        let mut plain = grape_json(&["--noise", noise], &a);
        let mut one = grape_json(&["--noise", noise, "--qubits", "1"], &b);
        assert!(
            (plain["qfi"].as_f64().unwrap() - want).abs() < 5e-5,
            "{plain}"
        );
        for v in [&mut plain, &mut one] {
            let o = v.as_object_mut().unwrap();
            o.remove("seconds");
            o.remove("out");
        }
        assert_eq!(plain, one);
        assert_eq!(
            std::fs::read_to_string(&a).unwrap(),
            std::fs::read_to_string(&b).unwrap()
        );
    }
}

#[test]
fn two_qubits_report_the_reference_lines_and_replay() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("n2.csv");
    let args = ["--noise", "dephasing", "--qubits", "2", "--restarts", "1"];
    let v = grape_json(&[&args[..], &["--max-iter", "15"]].concat(), &out);
    let f1 = v["one_qubit_qfi"].as_f64().unwrap();
    assert_eq!(v["qubits"], 2);
    assert_eq!(v["probe"], "product");
    assert!((v["sql"].as_f64().unwrap() - 2.0 * f1).abs() < 1e-12);
    assert!((v["heisenberg"].as_f64().unwrap() - 4.0 * f1).abs() < 1e-12);
    assert_eq!(v["noiseless_limit"].as_f64().unwrap(), 100.0);
    let f = v["qfi"].as_f64().unwrap();
    assert!(f > v["no_control_qfi"].as_f64().unwrap(), "{v}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(text.lines().count(), 51);
    assert_eq!(
        text.lines().next().unwrap(),
        "q0_mu_x,q0_mu_y,q0_mu_z,q1_mu_x,q1_mu_y,q1_mu_z,zz_q0_q1"
    );
    let o = qgail(&[
        "sensor",
        "qfi",
        "--noise",
        "dephasing",
        "--qubits",
        "2",
        "--controls",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let q: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((q["qfi"].as_f64().unwrap() - f).abs() < 1e-10 * f);
    // One-qubit controls are refused by name for two qubits.
    let one = dir.path().join("one.csv");
    grape_json(
        &["--noise", "dephasing", "--max-iter", "2", "--restarts", "1"],
        &one,
    );
    let o = qgail(&[
        "sensor",
        "qfi",
        "--noise",
        "dephasing",
        "--qubits",
        "2",
        "--controls",
        one.to_str().unwrap(),
    ]);
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(
        !o.status.success() && err.contains("expected 7 columns"),
        "{err}"
    );
    // The text names every reference line.
    let o = qgail(
        &[
            &["sensor", "grape"][..],
            &args,
            &[
                "--max-iter",
                "2",
                "--probe",
                "ghz",
                "--out",
                out.to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    let s = String::from_utf8(o.stdout).unwrap();
    for key in [
        "2 qubits (ghz probe)",
        "one-qubit GRAPE F1",
        "SQL n·F1",
        "Heisenberg n²·F1",
        "noiseless (nT)²",
        "max |zz coupling|",
    ] {
        assert!(s.contains(key), "{s}");
    }
}

#[test]
fn qubits_out_of_range_give_one_clear_line() {
    for n in ["0", "5"] {
        let o = qgail(&[
            "sensor",
            "grape",
            "--noise",
            "dephasing",
            "--qubits",
            n,
            "--out",
            "/tmp/x.csv",
        ]);
        assert_eq!(o.status.code(), Some(2));
        let err = String::from_utf8(o.stderr).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains("`qubits` must be between 1 and 4"), "{err}");
    }
}

#[test]
fn scaling_writes_the_figure_and_its_table() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("q.png");
    let o = qgail(&[
        "sensor",
        "scaling",
        "--noise",
        "dephasing",
        "--max-qubits",
        "2",
        "--restarts",
        "1",
        "--max-iter",
        "5",
        "--out",
        png.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (r1, r2) = (&rows[0], &rows[1]);
    let f1 = r1["grape_product"].as_f64().unwrap();
    assert_eq!(r1["grape_ghz"], r1["grape_product"]);
    assert!((r1["no_control_product"].as_f64().unwrap() - 12.1238).abs() < 5e-5);
    assert!((r2["sql"].as_f64().unwrap() - 2.0 * f1).abs() < 1e-12);
    assert!((r2["heisenberg"].as_f64().unwrap() - 4.0 * f1).abs() < 1e-12);
    assert_eq!(r2["noiseless"].as_f64().unwrap(), 100.0);
    let bytes = std::fs::read(&png).unwrap();
    assert!(bytes.starts_with(b"\x89PNG") && bytes.len() > 10_000);
    let csv = std::fs::read_to_string(dir.path().join("q.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 3, "{csv}");
    assert!(lines[0].starts_with("n,grape_product,grape_ghz,no_control_product"));
    assert!(lines[2].starts_with("2,"));
    let o = qgail(&[
        "sensor",
        "scaling",
        "--noise",
        "dephasing",
        "--max-qubits",
        "5",
        "--out",
        png.to_str().unwrap(),
    ]);
    let err = String::from_utf8(o.stderr).unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("--max-qubits: must be between 1 and 4, is 5"),
        "{err}"
    );
}
