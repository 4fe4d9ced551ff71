//! Divergence: a run that meets a non-finite value stops with one line naming the
//! iteration, the loss and the key to change, and the checkpoint of the last good iteration
//! still restores and trains; the inputs that used to produce NaN (an expert outlier, a huge
//! learning rate) are refused before training, naming the field.

mod guard_common;

use std::collections::BTreeMap;

use candle_core::DType;
use guard_common::{one_line_error, qgail_env, tiny_gail};
use qgail_core::gail::algorithm::Gail;
use qgail_core::nn::Checkpoint;
use qgail_core::rl::demos::{DemoActions, Demonstrations};

fn snapshot(g: &Gail) -> (Checkpoint, String) {
    let ckpt = Checkpoint {
        tensors: g.checkpoint_tensors().unwrap().into_iter().collect(),
        metadata: BTreeMap::new(),
    };
    (
        ckpt,
        serde_json::to_string(&g.resume_state().unwrap()).unwrap(),
    )
}

/// `ckpt` with every weight of the tensors whose name starts with `prefix` set to 1e38: finite,
/// but any product with it overflows float32 (what a learning rate far too large leaves behind).
fn poisoned(ckpt: &Checkpoint, prefix: &str) -> Checkpoint {
    let mut out = Checkpoint {
        tensors: ckpt.tensors.clone(),
        metadata: BTreeMap::new(),
    };
    let mut hit = 0;
    for (name, t) in out.tensors.iter_mut() {
        if name.starts_with(prefix) && name.ends_with("weight") {
            *t = (t.ones_like().unwrap() * 1e38)
                .unwrap()
                .to_dtype(DType::F32)
                .unwrap();
            hit += 1;
        }
    }
    assert!(hit > 0, "no weight tensor under `{prefix}`");
    out
}

#[test]
fn divergence_names_iteration_loss_and_key_and_the_last_good_checkpoint_trains_on() {
    for kind in ["qc", "mlp"] {
        for (prefix, what, key) in [
            ("critic.", "non-finite value", "value.lr"),
            ("disc.layer", "discriminator", "disc.lr"),
        ] {
            let mut a = tiny_gail(kind, 0);
            a.iteration().unwrap();
            let (good, state) = snapshot(&a);
            let state = serde_json::from_str(&state).unwrap();

            let mut b = tiny_gail(kind, 0);
            b.restore(&poisoned(&good, prefix), &state).unwrap();
            let e = b.iteration().unwrap_err().to_string();
            assert!(
                e.starts_with("training diverged at iteration 2: ")
                    && e.contains(what)
                    && e.contains(key),
                "{kind} {prefix}: {e}"
            );

            // The last good checkpoint is untouched by the failure and takes the same step as
            // the run that never diverged.
            let mut c = tiny_gail(kind, 0);
            c.restore(&good, &state).unwrap();
            let (sa, sc) = (a.iteration().unwrap(), c.iteration().unwrap());
            assert_eq!(sa.ppo.policy_loss, sc.ppo.policy_loss, "{kind} {prefix}");
            assert!(sc.ppo.policy_loss.is_finite() && sc.disc.loss.is_finite());
        }
    }
}

/// `qgail train --quiet --config PRESET --out-dir OUT --set S...`.
fn train(preset: &str, out: &std::path::Path, sets: &[&str]) -> std::process::Output {
    let out = out.to_str().unwrap();
    let mut args = vec!["train", "--quiet", "--config", preset, "--out-dir", out];
    for s in sets {
        args.extend(["--set", s]);
    }
    qgail_env(&args, &[])
}

#[test]
fn a_huge_learning_rate_is_refused_before_training_for_gail_and_qgail() {
    let dir = tempfile::tempdir().unwrap();
    for preset in ["configs/cartpole_gail.toml", "configs/cartpole_qgail.toml"] {
        for set in ["disc.lr=1e30", "value.lr=1e30"] {
            let o = train(preset, dir.path(), &[set]);
            let key = set.split('=').next().unwrap();
            one_line_error(
                &o,
                &[&format!("`{key}`"), "learning rate must be in [0, 10]"],
            );
        }
    }
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "no run directory"
    );
}

#[test]
fn an_expert_outlier_is_refused_naming_the_array_and_row() {
    let dir = tempfile::tempdir().unwrap();
    let mut obs = vec![0.01; 4 * 30];
    obs[4 * 17 + 2] = 1e30;
    let d = Demonstrations {
        env_id: "CartPole-v1".into(),
        algo: "ppo".into(),
        seed: Some(0),
        obs_dim: 4,
        observations: obs,
        actions: DemoActions::Discrete(vec![0; 30]),
        rewards: vec![1.0; 30],
        episode_lengths: vec![30],
        episode_returns: vec![30.0],
        qfi: None,
        terminated: None,
        truncated: None,
    };
    let path = dir.path().join("outlier.npz");
    d.save(&path).unwrap();
    for preset in ["configs/cartpole_gail.toml", "configs/cartpole_qgail.toml"] {
        let expert = format!("expert={}", path.display());
        let o = train(
            preset,
            &dir.path().join("runs"),
            &[&expert, "expert_episodes=0"],
        );
        one_line_error(
            &o,
            &["outlier.npz", "`observations` row 17 column 2 is 1e30"],
        );
    }
    // The output directory is checked (created) first; no run directory is made in it.
    let runs = dir.path().join("runs");
    assert_eq!(
        std::fs::read_dir(runs).unwrap().count(),
        0,
        "no run directory"
    );
}
