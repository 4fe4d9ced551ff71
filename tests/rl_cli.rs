//! Smoke runs of `qgail expert` through the binary (a few PPO iterations), `--from`
//! reloading, and clear one-line errors.

use std::process::Command;

fn qgail(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_qgail"))
        .args(args)
        .output()
        .expect("run qgail")
}

#[test]
fn ppo_expert_trains_records_and_reloads() -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("cp.npz");
    let out_s = out.to_str().unwrap();
    let o = qgail(&[
        "expert",
        "--env",
        "CartPole-v1",
        "--algo",
        "ppo",
        "--episodes",
        "3",
        "--out",
        out_s,
        "--seed",
        "1",
        "--quiet",
        "--set",
        "total_timesteps=512",
        "--set",
        "eval_every=0",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = qgail_core::rl::demos::Demonstrations::load(&out)?;
    assert_eq!(
        (d.num_episodes(), d.env_id.as_str(), d.algo.as_str()),
        (3, "CartPole-v1", "ppo")
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("cp.json"))?)?;
    assert_eq!(summary["train_env_steps"], 512);
    let csv = std::fs::read_to_string(dir.path().join("cp.metrics.csv"))?;
    assert_eq!(csv.lines().count(), 3, "header + 2 iterations");
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .contains("approx_kl,clip_fraction,explained_variance"));

    // Reload the checkpoint: the same deterministic policy records the same episodes.
    let again = dir.path().join("again.npz");
    let ck = dir.path().join("cp.safetensors");
    let o = qgail(&[
        "expert",
        "--env",
        "CartPole-v1",
        "--algo",
        "ppo",
        "--episodes",
        "3",
        "--out",
        again.to_str().unwrap(),
        "--seed",
        "1",
        "--quiet",
        "--from",
        ck.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d2 = qgail_core::rl::demos::Demonstrations::load(&again)?;
    assert_eq!(d2.observations, d.observations);

    // A checkpoint for another environment is refused.
    let o = qgail(&[
        "expert",
        "--env",
        "Acrobot-v1",
        "--algo",
        "ppo",
        "--out",
        again.to_str().unwrap(),
        "--from",
        ck.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("CartPole-v1") && err.lines().count() == 1,
        "{err}"
    );
    Ok(())
}

#[test]
fn bad_inputs_give_one_clear_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.npz");
    let out = out.to_str().unwrap();
    for (args, needle) in [
        (
            vec!["--env", "Pong-v5", "--algo", "ppo"],
            "unknown environment id `Pong-v5`",
        ),
        (
            vec![
                "--env",
                "CartPole-v1",
                "--algo",
                "ppo",
                "--set",
                "ppo.num_epoch=3",
            ],
            "`ppo.num_epoch`",
        ),
        (
            vec![
                "--env",
                "CartPole-v1",
                "--algo",
                "ppo",
                "--set",
                "ppo.gamma=2.0",
            ],
            "gamma",
        ),
        (
            vec![
                "--env",
                "CartPole-v1",
                "--algo",
                "ppo",
                "--set",
                "num_envs=\"eight\"",
            ],
            "num_envs",
        ),
    ] {
        let mut a = vec!["expert", "--out", out, "--quiet"];
        a.extend(args);
        let o = qgail(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{a:?}");
        assert!(
            err.contains(needle) && err.trim().lines().count() == 1,
            "{a:?}: {err}"
        );
    }
}

#[test]
fn grape_expert_follows_the_grape_controls() -> anyhow::Result<()> {
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("g.npz");
    let o = qgail(&[
        "expert",
        "--env",
        "sensor-dephasing",
        "--algo",
        "grape",
        "--episodes",
        "2",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = qgail_core::rl::demos::Demonstrations::load(&out)?;
    assert_eq!((d.num_episodes(), d.algo.as_str()), (2, "grape"));
    assert_eq!(d.episode_lengths, vec![50, 50], "T/Δt = 5/0.1 steps");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("g.json"))?)?;
    let (grape, recorded) = (
        summary["grape_qfi"].as_f64().unwrap(),
        summary["mean_final_qfi"].as_f64().unwrap(),
    );
    assert!(
        (grape - recorded).abs() < 1e-9 * grape,
        "{grape} vs {recorded}"
    );
    assert!(grape > summary["no_control_qfi"].as_f64().unwrap());
    // GRAPE on a classic task is refused with one line.
    let o = qgail(&[
        "expert",
        "--env",
        "CartPole-v1",
        "--algo",
        "grape",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("quantum sensor") && err.trim().lines().count() == 1,
        "{err}"
    );
    Ok(())
}
