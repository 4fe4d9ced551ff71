//! Helpers shared by the guard tests (a module, not a test binary of its own).
#![allow(dead_code)] // each test binary uses some of them

use std::path::Path;
use std::process::{Command, Output};

/// Run the `qgail` binary in the crate root with extra environment variables.
pub fn qgail_env(args: &[&str], envs: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_qgail"));
    c.args(args).current_dir(env!("CARGO_MANIFEST_DIR"));
    for (k, v) in envs {
        c.env(k, v);
    }
    c.output().expect("run qgail")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// An `.npy` with the given header fields and raw data (version 1.0, unpadded).
pub fn npy(descr: &str, shape: &str, data: &[u8]) -> Vec<u8> {
    let dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(dict.len() as u16 + 1).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out.push(b'\n');
    out.extend_from_slice(data);
    out
}

/// Exit 2 (a usage or config error) and exactly one stderr line containing every piece of
/// `wanted`; returns it.
pub fn one_line_error(o: &Output, wanted: &[&str]) -> String {
    one_line_failure(o, 2, wanted)
}

/// Exit `code` (1: a failure while running, 2: bad input, 3: a diverged run) and exactly one
/// stderr line containing every piece of `wanted`, and no panic; returns it.
pub fn one_line_failure(o: &Output, code: i32, wanted: &[&str]) -> String {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(code), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    for w in wanted {
        assert!(err.contains(w), "missing `{w}` in: {err}");
    }
    err
}

/// A tiny (Q)GAIL trainer on CartPole-v1 (`kind` = `qc` or `mlp`) against 100 random
/// near-upright expert pairs, for tests of its state and guards.
pub fn tiny_gail(kind: &str, seed: u64) -> qgail_core::gail::algorithm::Gail {
    tiny_gail_with(kind, seed, &[])
}

/// [`tiny_gail`] with further `--set` overrides.
pub fn tiny_gail_with(kind: &str, seed: u64, extra: &[&str]) -> qgail_core::gail::algorithm::Gail {
    use qgail_core::envs::{Action, Space};
    use rand::Rng as _;
    let mut sets: Vec<String> = [
        format!("policy.kind=\"{kind}\""),
        "policy.hidden=[16]".into(),
        "num_envs=2".into(),
        "steps_per_iter=64".into(),
        "ppo.minibatch_size=32".into(),
        "ppo.epochs=2".into(),
        "disc.batch_size=32".into(),
        "disc.updates_per_iter=2".into(),
        format!("seed={seed}"),
    ]
    .into();
    sets.extend(extra.iter().map(|s| s.to_string()));
    let cfg = qgail_core::gail::config::GailConfig::from_toml_str("", "test", &sets).unwrap();
    let mut expert = qgail_core::gail::pairs::Pairs::new(4, 2);
    let mut r = qgail_core::rng::rng(7);
    for _ in 0..100 {
        let obs: Vec<f64> = (0..4).map(|_| r.random_range(-0.1..0.1)).collect();
        let a = Action::Discrete(r.random_range(0..2));
        expert.push(&obs, &a, &Space::Discrete { n: 2 });
    }
    qgail_core::gail::algorithm::Gail::new(cfg, expert).unwrap()
}

/// `episodes` CartPole "expert" episodes of `len` random actions from near-upright states.
pub fn random_demos(path: &Path, len: usize, episodes: usize) {
    use qgail_core::rl::demos::{DemoActions, Demonstrations};
    use rand::Rng as _;
    let mut r = qgail_core::rng::rng(3);
    let n = len * episodes;
    Demonstrations {
        env_id: "CartPole-v1".into(),
        algo: "test".into(),
        seed: Some(0),
        obs_dim: 4,
        observations: (0..4 * n).map(|_| r.random_range(-0.05..0.05)).collect(),
        actions: DemoActions::Discrete((0..n).map(|_| r.random_range(0..2)).collect()),
        rewards: vec![1.0; n],
        episode_lengths: vec![len; episodes],
        episode_returns: vec![len as f64; episodes],
        qfi: None,
        terminated: None,
        truncated: None,
    }
    .save(path)
    .unwrap();
}
