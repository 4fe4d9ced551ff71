//! Smoke tests of `qgail env replay`, `qgail env list` and `qgail bench env`.

use std::path::Path;
use std::process::{Command, Output};

use serde_json::{json, Value};

fn qgail(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_qgail"))
        .args(args)
        .output()
        .unwrap()
}

/// Replay `input` (written as given) and return the process output and the output path.
fn replay_text(dir: &Path, input: &str) -> (Output, std::path::PathBuf) {
    let (inp, out) = (dir.join("cases.json"), dir.join("out.json"));
    std::fs::write(&inp, input).unwrap();
    let o = qgail(&[
        "env",
        "replay",
        "--input",
        inp.to_str().unwrap(),
        "--output",
        out.to_str().unwrap(),
    ]);
    (o, out)
}

/// The single error line of a failed run.
fn error_line(o: &Output) -> String {
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr).trim_end().to_string();
    assert_eq!(err.lines().count(), 1, "one line expected: {err}");
    assert!(err.starts_with("error: "), "{err}");
    err
}

#[test]
fn replay_writes_trajectories() {
    let dir = tempfile::tempdir().unwrap();
    let cases = json!([
        {"env": "CartPole-v1", "state": [0.0, 0.0, 0.0, 0.0], "actions": vec![1; 30]},
        {"env": "MountainCar-v0", "state": [-0.5, 0.0], "actions": [0, 1, 2]},
        {"env": "Acrobot-v1", "state": [0.0, 0.0, 0.0, 0.0], "actions": vec![2; 600]},
    ]);
    let (o, out) = replay_text(dir.path(), &cases.to_string());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out: Value = serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap();
    let len = |i: usize| out[i]["rewards"].as_array().unwrap().len();
    assert!(len(0) < 30 && out[0]["terminated"][len(0) - 1] == true);
    assert_eq!(len(1), 3);
    assert_eq!(out[1]["observations"][2].as_array().unwrap().len(), 2);
    // Acrobot held at full torque never swings up: truncated at 500 of the 600 actions.
    assert_eq!(len(2), 500);
    assert_eq!(out[2]["truncated"][499], true);
    assert_eq!(out[2]["observations"][0].as_array().unwrap().len(), 6);
}

#[test]
fn replay_errors_are_one_clear_line() {
    let dir = tempfile::tempdir().unwrap();
    let e = error_line(
        &replay_text(
            dir.path(),
            r#"[{"env": "CartPole-v0", "state": [0,0,0,0], "actions": [0]}]"#,
        )
        .0,
    );
    assert!(
        e.contains("case 0: unknown environment id `CartPole-v0` (known: CartPole-v1"),
        "{e}"
    );
    let e = error_line(
        &replay_text(
            dir.path(),
            r#"[{"env": "CartPole-v1", "state": [0,0,NaN,0], "actions": [0]}]"#,
        )
        .0,
    );
    assert!(e.contains("not valid JSON (JSON has no NaN"), "{e}");
    let e = error_line(
        &replay_text(
            dir.path(),
            r#"[{"env": "CartPole-v1", "state": [0,0,0], "actions": [0]}]"#,
        )
        .0,
    );
    assert!(
        e.ends_with("case 0: invalid state for CartPole-v1: expected 4 components, got 3"),
        "{e}"
    );
    let e = error_line(
        &replay_text(
            dir.path(),
            r#"[{"env": "CartPole-v1", "state": [0,0,0,0], "actions": [0, 2]}]"#,
        )
        .0,
    );
    assert!(
        e.ends_with("actions[1]: invalid action for CartPole-v1: action 2 is out of range 0..2"),
        "{e}"
    );
    let e = error_line(
        &replay_text(
            dir.path(),
            r#"[{"env": "CartPole-v1", "state": [0,0,0,0], "actions": [true]}]"#,
        )
        .0,
    );
    assert!(
        e.ends_with("actions[0] must be a non-negative integer, got true"),
        "{e}"
    );
    let o = qgail(&[
        "env",
        "replay",
        "--input",
        "/nonexistent/cases.json",
        "--output",
        "/tmp/x.json",
    ]);
    assert!(error_line(&o).contains("cannot read --input /nonexistent/cases.json"));
}

#[test]
fn replay_of_the_fixture_runs_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let fixture = include_str!("../crates/qgail-core/tests/fixtures/gymnasium_classic.json");
    let (o, out) = replay_text(dir.path(), fixture);
    assert!(o.status.success());
    let recorded: Value = serde_json::from_str(fixture).unwrap();
    let ours: Value = serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap();
    for (a, b) in recorded
        .as_array()
        .unwrap()
        .iter()
        .zip(ours.as_array().unwrap())
    {
        assert_eq!(a["terminated"], b["terminated"]);
        assert_eq!(a["name"], b["name"]);
    }
}

#[test]
fn list_names_every_environment() {
    let o = qgail(&["env", "list"]);
    let text = String::from_utf8_lossy(&o.stdout);
    for id in ["CartPole-v1", "MountainCar-v0", "Acrobot-v1"] {
        assert!(text.contains(id), "{text}");
    }
    assert!(text.contains("time limit 200 steps"));
}

#[test]
fn bench_env_reports_json() {
    let o = qgail(&[
        "bench",
        "env",
        "--envs",
        "CartPole-v1,Acrobot-v1",
        "--steps",
        "2000",
        "--repeats",
        "1",
        "--num-envs",
        "4",
        "--threads",
        "2",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: Value = serde_json::from_slice(&o.stdout).unwrap();
    let results = report["results"].as_array().unwrap();
    assert_eq!(results.len(), 6);
    for r in results {
        assert!(r["steps_per_sec"].as_f64().unwrap() > 0.0, "{r}");
    }
    assert_eq!(results[1]["mode"], "vec-serial");
    assert_eq!(results[2]["num_envs"], 4);
    let e = error_line(&qgail(&[
        "bench",
        "env",
        "--envs",
        "Pendulum-v1",
        "--steps",
        "10",
    ]));
    assert!(e.contains("unknown environment id `Pendulum-v1`"), "{e}");
}
