//! Smoke run of `qgail expert --env sensor-dephasing --algo a3c-ppo` through the binary
//! (two iterations of two workers) and `--from` reloading.

use std::path::Path;
use std::process::{Command, Output};

fn qgail(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_qgail"))
        .args(args)
        .output()
        .expect("run qgail")
}

/// `qgail expert --env sensor-dephasing --algo a3c-ppo --episodes N --out OUT --quiet`
/// followed by `extra`.
fn sensor_expert(episodes: &str, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "expert",
        "--env",
        "sensor-dephasing",
        "--algo",
        "a3c-ppo",
        "--episodes",
        episodes,
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ];
    args.extend(extra);
    qgail(&args)
}

#[test]
fn a3c_ppo_expert_trains_records_and_reloads() -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("s.npz");
    let out_s = out.to_str().unwrap();
    let o = sensor_expert(
        "2",
        &out,
        &[
            "--seed",
            "3",
            "--set",
            "workers=2",
            "--set",
            "iterations=2",
            "--set",
            "ppo.epochs=2",
            "--set",
            "policy_hidden=[16]",
            "--set",
            "value_hidden=[16]",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = qgail_core::rl::demos::Demonstrations::load(&out)?;
    assert_eq!(
        (d.num_episodes(), d.num_steps(), d.algo.as_str()),
        (2, 100, "a3c-ppo")
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("s.json"))?)?;
    assert_eq!(summary["train_env_steps"], 2 * 2 * 50);
    // The default preset trains with C = 1000 (recorded), `preset=paper` with eq 33 as is.
    assert_eq!(summary["a3c_ppo_preset"], "final-qfi");
    assert_eq!(summary["train_env_set"][0], "final_factor=1000");
    let qfi = summary["mean_final_qfi"].as_f64().unwrap();
    assert!(
        qfi > 0.0 && qfi < 25.0,
        "final QFI {qfi} must lie in (0, T²]"
    );
    // The recorded deterministic episode is the best evaluated one.
    assert!(
        (summary["best_eval_final_qfi"].as_f64().unwrap() - qfi).abs() < 1e-9,
        "{summary}"
    );
    let csv = std::fs::read_to_string(dir.path().join("s.metrics.csv"))?;
    assert_eq!(csv.lines().count(), 3, "{csv}");
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .contains("approx_kl,clip_fraction,explained_variance"));

    let again = dir.path().join("again.npz");
    let ck = dir.path().join("s.safetensors");
    let o = sensor_expert("2", &again, &["--from", ck.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d2 = qgail_core::rl::demos::Demonstrations::load(&again)?;
    assert_eq!(d.episode_returns, d2.episode_returns);

    let paper = dir.path().join("p.npz");
    let o = sensor_expert(
        "1",
        &paper,
        &[
            "--set",
            "preset=paper",
            "--set",
            "workers=2",
            "--set",
            "iterations=1",
            "--set",
            "policy_hidden=[8]",
            "--set",
            "value_hidden=[8]",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("p.json"))?)?;
    assert_eq!(summary["a3c_ppo_preset"], "paper");
    assert_eq!(summary["train_env_set"].as_array().map(Vec::len), Some(0));
    // A3C+PPO needs continuous actions.
    let o = qgail(&[
        "expert",
        "--env",
        "CartPole-v1",
        "--algo",
        "a3c-ppo",
        "--out",
        out_s,
        "--quiet",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("continuous"));
    Ok(())
}
