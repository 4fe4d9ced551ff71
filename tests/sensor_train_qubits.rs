//! The two-qubit sensor through the command line: a GRAPE expert recorded on
//! `sensor-dephasing-n2`, two iterations of its QGAIL and GAIL presets, and the evaluated
//! controls replayed by `qgail sensor qfi --qubits 2`, which gives the evaluated QFI.

use std::process::Command;

fn qgail(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_qgail"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run qgail")
}

fn ok(o: &std::process::Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).to_string()
}

#[test]
fn two_qubit_presets_train_on_a_grape_expert_and_their_controls_replay() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_string_lossy().to_string();
    let expert = p("e.npz");
    let mut args = vec!["expert", "--env", "sensor-dephasing-n2", "--algo", "grape"];
    args.extend(["--episodes", "2", "--quiet", "--out", &expert]);
    ok(&qgail(&args));
    let json = std::fs::read_to_string(p("e.json")).unwrap();
    let summary: serde_json::Value = serde_json::from_str(&json).unwrap();
    let grape = summary["grape_qfi"].as_f64().unwrap();
    assert!(
        (summary["mean_final_qfi"].as_f64().unwrap() - grape).abs() < 1e-9 * grape,
        "{summary}"
    );
    assert!(
        grape > 2.0 * 15.2186,
        "two-qubit GRAPE beats two paper qubits: {grape}"
    );

    for preset in ["sensor_dephasing_n2_qgail", "sensor_dephasing_n2_gail"] {
        let runs = p(&format!("runs-{preset}"));
        let mut args: Vec<String> = ["train", "--config", preset, "--quiet", "--out-dir", &runs]
            .iter()
            .map(|s| s.to_string())
            .collect();
        for s in [
            format!("expert={expert}"),
            "expert_episodes=0".into(),
            "iterations=2".into(),
            "num_envs=2".into(),
            "steps_per_iter=100".into(),
            "eval_every=1".into(),
            "ppo.epochs=1".into(),
            "ppo.minibatch_size=50".into(),
            "disc.batch_size=32".into(),
            "bc.epochs=1".into(),
        ] {
            args.extend(["--set".into(), s]);
        }
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        ok(&qgail(&refs));
        let run = std::fs::read_dir(&runs)
            .unwrap()
            .next()
            .unwrap()
            .unwrap()
            .path();
        let csv = p(&format!("{preset}.csv"));
        let line = ok(&qgail(&[
            "eval",
            "--run",
            run.to_str().unwrap(),
            "--episodes",
            "1",
            "--controls",
            &csv,
        ]));
        let evaluated: f64 = line
            .rsplit("mean final QFI ")
            .next()
            .unwrap()
            .trim()
            .parse()
            .unwrap();
        let text = std::fs::read_to_string(&csv).unwrap();
        assert_eq!(text.lines().count(), 51, "{text}");
        assert_eq!(text.lines().next().unwrap(), "u0,u1,u2,u3,u4,u5,u6");
        let out = ok(&qgail(&[
            "sensor",
            "qfi",
            "--noise",
            "dephasing",
            "--qubits",
            "2",
            "--controls",
            &csv,
            "--json",
        ]));
        let replayed = serde_json::from_str::<serde_json::Value>(&out).unwrap()["qfi"]
            .as_f64()
            .unwrap();
        assert!(
            (replayed - evaluated).abs() < 1e-3,
            "{preset}: {replayed} vs {evaluated}"
        );
    }
}

/// A malformed qubit count in a task id is one `error:` line naming the part, exit code 2.
#[test]
fn bad_qubit_ids_give_one_line_and_exit_code_2() {
    for (id, says) in [
        (
            "sensor-dephasing-n9",
            "`n9`: the number of qubits must be 1 to 4",
        ),
        (
            "sensor-dephasing-n1",
            "write this task as `sensor-dephasing`",
        ),
    ] {
        let o = qgail(&[
            "expert",
            "--env",
            id,
            "--algo",
            "grape",
            "--out",
            "/dev/null",
        ]);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(2), "{id}: {err}");
        assert!(
            err.starts_with("error:") && err.contains(says),
            "{id}: {err}"
        );
        assert_eq!(err.trim_end().lines().count(), 1, "{id}: {err}");
    }
}
