//! `qgail sensor grape|qfi --params omega,eta`: the two-parameter sensor from the command line
//! (QFI matrix, Tr(W F⁻¹), classical Fisher information) and its error lines.

use std::process::Command;

fn qgail(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_qgail"))
        .args(args)
        .output()
        .expect("run qgail")
}

fn json(args: &[&str]) -> serde_json::Value {
    let o = qgail(args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn matrix(v: &serde_json::Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

#[test]
fn grape_lowers_the_bound_and_qfi_replays_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("mp.csv");
    let out_s = out.to_str().unwrap();
    let base = ["--noise", "dephasing", "--params", "omega,eta"];
    let g = json(
        &[
            &["sensor", "grape", "--json", "--out", out_s][..],
            &base,
            &["--restarts", "1", "--max-iter", "20"],
        ]
        .concat(),
    );
    let bound = g["weighted_bound"].as_f64().unwrap();
    let nc = g["no_control_weighted_bound"].as_f64().unwrap();
    assert!(bound > 0.0 && bound < nc, "{g}");
    assert_eq!(g["params"], "omega,eta");
    let f = matrix(&g["qfi_matrix"]);
    assert_eq!((f.len(), f[0].len()), (2, 2));
    assert!((f[0][1] - f[1][0]).abs() < 1e-12);
    // Tr(F⁻¹) of the 2×2 matrix.
    let det = f[0][0] * f[1][1] - f[0][1] * f[1][0];
    assert!(((f[0][0] + f[1][1]) / det - bound).abs() < 1e-9 * bound);

    let q = json(&[&["sensor", "qfi", "--json", "--controls", out_s][..], &base].concat());
    assert!(
        (q["weighted_bound"].as_f64().unwrap() - bound).abs() < 1e-12 * bound,
        "{q}"
    );
    assert_eq!(q["clipped"], 0);
    // One qubit, one basis, two outcomes: the classical Fisher matrix has rank one.
    assert!(q["cfi"]["x"]["bound"].is_null(), "{q}");
    let pauli = q["cfi"]["pauli"]["bound"].as_f64().unwrap();
    assert!(
        pauli >= bound,
        "the classical bound is above the quantum one: {q}"
    );

    // Weights: W = diag(1, 4) changes the bound to F⁻¹_11 + 4 F⁻¹_22 of the same controls.
    let w = json(
        &[
            &[
                "sensor",
                "qfi",
                "--json",
                "--controls",
                out_s,
                "--weights",
                "1,4",
            ][..],
            &base,
        ]
        .concat(),
    );
    let want = (f[1][1] + 4.0 * f[0][0]) / det;
    assert!(
        (w["weighted_bound"].as_f64().unwrap() - want).abs() < 1e-9 * want,
        "{w}"
    );
}

#[test]
fn bad_parameters_and_weights_give_one_clear_line() {
    for (extra, says) in [
        (&["--params", "omega,phi"][..], "unknown parameter `phi`"),
        (&["--params", "eta"][..], "must include omega"),
        (&["--weights", "1,2"][..], "--weights"),
        (
            &["--params", "omega,eta", "--weights", "1"][..],
            "`weights`",
        ),
        (
            &["--params", "omega,eta", "--weights", "1,nan"][..],
            "`weights`",
        ),
        (
            &["--params", "omega,eta", "--weights", "1,-2"][..],
            "`weights`",
        ),
    ] {
        let o = qgail(
            &[
                &[
                    "sensor",
                    "grape",
                    "--noise",
                    "dephasing",
                    "--out",
                    "/tmp/never.csv",
                ][..],
                extra,
            ]
            .concat(),
        );
        assert!(!o.status.success(), "{extra:?}");
        let err = String::from_utf8(o.stderr).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "{extra:?}: {err}");
        assert!(err.contains(says), "{extra:?}: {err}");
    }
}
