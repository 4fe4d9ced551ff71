//! QGAIL actually learns: from a real PPO expert (recorded here), the CartPole-v1 preset's
//! quantum policy reaches a mean true return of at least 450 over 20 evaluation episodes
//! within the preset's budget (60 iterations, run to the end: no stop on the true return).

use std::path::Path;
use std::process::Command;

fn qgail(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_qgail"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap()
}

fn ok(o: &std::process::Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn cartpole_qgail_learns_from_a_ppo_expert() {
    let dir = tempfile::tempdir().unwrap();
    let expert = dir.path().join("CartPole-v1.npz");
    let e = expert.to_str().unwrap();
    ok(&qgail(&[
        "expert",
        "--env",
        "CartPole-v1",
        "--algo",
        "ppo",
        "--out",
        e,
        "--quiet",
    ]));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(expert.with_extension("json")).unwrap())
            .unwrap();
    assert_eq!(
        report["mean_return"], 500.0,
        "the PPO expert balances the pole: {report}"
    );

    let runs = dir.path().join("runs");
    let set = |kv: &str| ["--set".to_string(), kv.to_string()];
    let mut args: Vec<String> = [
        "train",
        "--config",
        "configs/cartpole_qgail.toml",
        "--quiet",
        "--seed",
        "1",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.extend(["--out-dir".into(), runs.to_str().unwrap().into()]);
    for kv in [
        format!("expert={e}"),
        "stop_at_target=false".into(),
        "final_eval_episodes=20".into(),
    ] {
        args.extend(set(&kv));
    }
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    ok(&qgail(&refs));
    let run = std::fs::read_dir(&runs)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let s: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(Path::new(&run).join("summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(s["iterations"], 60);
    let r = s["mean_return"].as_f64().unwrap();
    assert!(
        r >= 450.0,
        "QGAIL's final mean return over 20 episodes is {r}: {s}"
    );
}
