//! Smoke run of `qgail expert --algo dqn` through the binary (a few hundred steps),
//! `--from` reloading, presets and clear one-line errors.

use std::process::Command;

fn qgail(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_qgail"))
        .args(args)
        .output()
        .expect("run qgail")
}

const SHORT: [&str; 12] = [
    "--set",
    "total_timesteps=600",
    "--set",
    "learning_starts=100",
    "--set",
    "eval_every=300",
    "--set",
    "eval_episodes=1",
    "--set",
    "buffer_size=500",
    "--set",
    "hidden=[32, 32]",
];

#[test]
fn dqn_expert_trains_records_and_reloads() -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("mc.npz");
    let out_s = out.to_str().unwrap();
    let mut args = vec![
        "expert",
        "--env",
        "MountainCar-v0",
        "--algo",
        "dqn",
        "--episodes",
        "3",
    ];
    args.extend(["--out", out_s, "--seed", "2", "--quiet"]);
    args.extend(SHORT);
    let o = qgail(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = qgail_core::rl::demos::Demonstrations::load(&out)?;
    assert_eq!(
        (d.num_episodes(), d.env_id.as_str(), d.algo.as_str()),
        (3, "MountainCar-v0", "dqn")
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("mc.json"))?)?;
    assert_eq!(summary["train_env_steps"], 600);
    let csv = std::fs::read_to_string(dir.path().join("mc.metrics.csv"))?;
    assert_eq!(
        csv.lines().count(),
        3,
        "header + evaluations at 300 and 600 steps:\n{csv}"
    );
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .starts_with("step,episodes,epsilon,loss,q_mean"));

    // The checkpoint reloads into the same greedy policy: identical recorded episodes.
    let again = dir.path().join("again.npz");
    let ck = dir.path().join("mc.safetensors");
    let o = qgail(&[
        "expert",
        "--env",
        "MountainCar-v0",
        "--algo",
        "dqn",
        "--episodes",
        "3",
        "--out",
        again.to_str().unwrap(),
        "--seed",
        "2",
        "--quiet",
        "--from",
        ck.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d2 = qgail_core::rl::demos::Demonstrations::load(&again)?;
    assert_eq!(d.episode_returns, d2.episode_returns);
    assert_eq!(d.actions, d2.actions);

    // A checkpoint of another task is refused with one line naming both.
    let o = qgail(&[
        "expert",
        "--env",
        "CartPole-v1",
        "--algo",
        "dqn",
        "--episodes",
        "1",
        "--out",
        again.to_str().unwrap(),
        "--quiet",
        "--from",
        ck.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("MountainCar-v0") && err.contains("CartPole-v1"),
        "{err}"
    );
    Ok(())
}

#[test]
fn dqn_expert_paper_preset_and_bad_overrides() -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("p.npz");
    let out_s = out.to_str().unwrap();
    let mut args = vec![
        "expert",
        "--env",
        "MountainCar-v0",
        "--algo",
        "dqn",
        "--episodes",
        "1",
    ];
    args.extend(["--out", out_s, "--quiet", "--set", "preset=paper"]);
    args.extend(SHORT);
    let o = qgail(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let ck = qgail_core::nn::load_checkpoint(
        &dir.path().join("p.safetensors"),
        &candle_core::Device::Cpu,
    )?;
    let cfg: qgail_core::rl::dqn::DqnConfig = serde_json::from_str(ck.meta("dqn_config")?)?;
    assert_eq!(
        (cfg.batch_size, cfg.gamma, cfg.learning_rate),
        (64, 0.99, 5e-4)
    );
    assert_eq!(
        cfg.exploration,
        qgail_core::rl::dqn::Exploration::PerEpisode {
            start: 1.0,
            decay: 0.9,
            end: 0.001
        }
    );

    for (set, needle) in [
        ("preset=fast", "unknown DQN preset `fast`"),
        ("gamma=2.0", "`gamma`"),
    ] {
        let o = qgail(&[
            "expert",
            "--env",
            "MountainCar-v0",
            "--algo",
            "dqn",
            "--out",
            out_s,
            "--quiet",
            "--set",
            set,
        ]);
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
    // DQN needs discrete actions: a clear error, not a panic.
    let o = qgail(&[
        "expert",
        "--env",
        "sensor-dephasing",
        "--algo",
        "dqn",
        "--out",
        out_s,
        "--quiet",
    ]);
    assert!(!o.status.success());
    Ok(())
}
