//! Smoke runs of `qgail sensor grape` / `qgail sensor qfi` and their error lines.

use std::process::Command;

fn qgail(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_qgail")).args(args).output().expect("run qgail")
}

#[test]
fn grape_then_qfi_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("controls.csv");
    let o = qgail(&["sensor", "grape", "--noise", "emission", "--restarts", "2", "--max-iter", "40", "--seed", "3", "--out", out.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let f = v["qfi"].as_f64().unwrap();
    assert!(f > 16.0 && (v["no_control_qfi"].as_f64().unwrap() - 15.1633).abs() < 1e-4);
    assert_eq!(v["noiseless_limit"].as_f64().unwrap(), 25.0);
    assert!(v["seconds"].as_f64().unwrap() >= 0.0);
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(text.lines().count(), 51);
    assert_eq!(text.lines().next().unwrap(), "mu_x,mu_y");
    let o = qgail(&["sensor", "qfi", "--noise", "emission", "--time", "5", "--controls", out.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let q: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((q["qfi"].as_f64().unwrap() - f).abs() < 1e-12);
    assert_eq!(q["clipped"].as_u64().unwrap(), 0);
    // Text output names every figure.
    let o = qgail(&["sensor", "qfi", "--noise", "emission", "--controls", out.to_str().unwrap()]);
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
        ("columns.csv", format!("mu_x,mu_y,mu_z\n{}0.1,0.2\n", &good[..good.len() - 12]), "expected 3 columns"),
        ("nan.csv", good.replacen("0.2", "NaN", 1), "`NaN` is not finite"),
        ("rows.csv", good[..good.len() - 12].to_string(), "expected 50 rows"),
        ("text.csv", good.replacen("0.3", "abc", 1), "`abc` is not a number"),
    ];
    for (name, body, needle) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, body).unwrap();
        let o = qgail(&["sensor", "qfi", "--noise", "dephasing", "--controls", path.to_str().unwrap()]);
        assert!(!o.status.success());
        let err = String::from_utf8(o.stderr).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.contains(needle) && err.contains(name), "{err}");
    }
    let o = qgail(&["sensor", "qfi", "--noise", "dephasing", "--controls", "/nonexistent.csv"]);
    assert_eq!(String::from_utf8(o.stderr).unwrap().trim_end().lines().count(), 1);
    let o = qgail(&["sensor", "grape", "--noise", "dephasing", "--bound=-1", "--out", "/tmp/x.csv"]);
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(!o.status.success() && err.contains("--bound"), "{err}");
    let o = qgail(&["sensor", "grape", "--noise", "dephasing", "--time", "5.05", "--out", "/tmp/x.csv"]);
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(!o.status.success() && err.contains("whole number"), "{err}");
}
