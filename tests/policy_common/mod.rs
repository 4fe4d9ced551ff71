//! Shared by the `policy_*` and `noise_eval` tests: a tiny trained run (random-action
//! demonstrations, two smoke iterations) and the `qgail` binary.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use candle_core::{DType, Tensor};
use qgail_core::envs::Action;
use qgail_core::policy::{ActionDist, Policy};
use qgail_core::rl::demos::{DemoActions, Demonstrations};
use rand::Rng as _;

pub fn qgail(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_qgail"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run qgail")
}

/// Standard output of a command that must succeed.
pub fn ok(args: &[&str]) -> String {
    let o = qgail(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "qgail {args:?}: {err}");
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// Episodes of uniformly random actions on a discrete-action task, saved as demonstrations.
fn random_discrete_demos(env_id: &str, path: &Path) {
    let mut env = qgail_core::tasks::make(env_id).unwrap();
    let qgail_core::envs::Space::Discrete { n } = env.action_space() else {
        panic!("{env_id} is not a discrete task")
    };
    let mut rng = qgail_core::rng::rng(11);
    let mut d = Demonstrations {
        env_id: env_id.into(),
        algo: "random".into(),
        seed: Some(11),
        obs_dim: env.observation_space().dim(),
        observations: vec![],
        actions: DemoActions::Discrete(vec![]),
        rewards: vec![],
        episode_lengths: vec![],
        episode_returns: vec![],
        qfi: None,
        terminated: None,
        truncated: None,
    };
    for e in 0..3u64 {
        let (mut o, mut len, mut ret) = (env.reset(Some(e)).unwrap(), 0, 0.0);
        loop {
            let a = rng.random_range(0..n);
            d.observations.extend(o.iter().copied());
            if let DemoActions::Discrete(v) = &mut d.actions {
                v.push(a as i64);
            }
            let s = env.step(&Action::Discrete(a)).unwrap();
            (o, len, ret) = (s.observation, len + 1, ret + s.reward);
            d.rewards.push(s.reward);
            if s.terminated || s.truncated || len == 50 {
                break;
            }
        }
        d.episode_lengths.push(len);
        d.episode_returns.push(ret);
    }
    d.save(path).unwrap();
}

/// A QGAIL run of `config` trained for two small iterations under `dir`, with `extra`
/// `--set` overrides; returns its run directory.
pub fn tiny_run(config: &str, env_id: &str, dir: &Path, extra: &[&str]) -> PathBuf {
    let expert = dir.join("expert.npz");
    random_discrete_demos(env_id, &expert);
    let out = dir.join("runs");
    let mut args = vec![
        "train".to_string(),
        "--config".into(),
        config.into(),
        "--quiet".into(),
        "--out-dir".into(),
        out.display().to_string(),
        "--set".into(),
        format!("expert={}", expert.display()),
    ];
    let smoke = [
        "iterations=2",
        "num_envs=2",
        "steps_per_iter=64",
        "final_eval_episodes=3",
        "expert_episodes=0",
        "ppo.epochs=1",
        "ppo.minibatch_size=32",
        "disc.batch_size=32",
        "disc.updates_per_iter=1",
    ];
    for s in smoke.iter().chain(extra) {
        args.extend(["--set".into(), s.to_string()]);
    }
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    ok(&refs);
    let mut runs: Vec<PathBuf> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(runs.len(), 1, "{runs:?}");
    runs.pop().unwrap()
}

/// A tiny QGAIL CartPole run under `dir` ([`tiny_run`]), as a path string.
pub fn cartpole_run(dir: &Path, extra: &[&str]) -> String {
    let run = tiny_run("configs/cartpole_qgail.toml", "CartPole-v1", dir, extra);
    run.display().to_string()
}

/// π(·|s) of a softmax-head policy for each row of `obs`, in f64.
pub fn probabilities(p: &dyn Policy, obs: &Tensor) -> Vec<Vec<f64>> {
    let ActionDist::Categorical { logits } = p.dist(obs).unwrap() else {
        panic!("not a softmax head")
    };
    let pr = candle_nn::ops::softmax(&logits, 1).unwrap();
    pr.to_dtype(DType::F64).unwrap().to_vec2().unwrap()
}
