//! Exact resume: a run killed with SIGKILL at any point and started again with the same
//! command (`train --run-dir`, which resumes an interrupted run) writes the same `metrics.csv`
//! as the run that was never interrupted, wall-time columns aside, and the same final
//! evaluation, and the same selected policy (`select = "expert-nll"`). (A second process on a live directory: tests/guard_lock_cli.rs.)

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

mod guard_common;

fn command(expert: &Path, run: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_qgail"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "train",
            "--quiet",
            "--config",
            "configs/cartpole_qgail.toml",
        ])
        .args(["--run-dir", run.to_str().unwrap()]);
    for s in [
        format!("expert={}", expert.display()),
        "expert_episodes=0".into(),
        "iterations=14".into(),
        "num_envs=2".into(),
        "steps_per_iter=256".into(),
        "eval_every=3".into(),
        "eval_episodes=2".into(),
        "final_eval_episodes=3".into(),
        "checkpoint_every=2".into(),
        "ppo.epochs=2".into(),
        "ppo.minibatch_size=64".into(),
        "disc.batch_size=64".into(),
        // Model selection's state (the selected policy so far) must resume exactly too.
        "select=expert-action".into(),
    ] {
        c.args(["--set", &s]);
    }
    c.env("RAYON_NUM_THREADS", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

fn rows(run: &Path) -> usize {
    std::fs::read_to_string(run.join("metrics.csv"))
        .map(|s| s.lines().count().saturating_sub(1))
        .unwrap_or(0)
}

/// `metrics.csv` without the wall-time columns (`wall_s` and the per-phase `*_s`).
fn metrics(run: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let keep: Vec<bool> = header.iter().map(|h| !h.ends_with("_s")).collect();
    assert!(keep.iter().filter(|k| !**k).count() >= 2, "{header:?}");
    std::iter::once(header.join(","))
        .chain(lines.map(str::to_string))
        .map(|l| {
            l.split(',')
                .zip(&keep)
                .filter(|(_, k)| **k)
                .map(|(v, _)| v.to_string())
                .collect()
        })
        .collect()
}

/// FNV-1a of bytes (to compare the selected policies of two runs).
fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf29ce484222325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100000001b3)
    })
}

fn final_eval(run: &Path) -> serde_json::Value {
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["checkpoint"], "selected", "{s}");
    // The file's header is a hash map (its byte order varies); compare what it holds.
    let ckpt = qgail_core::nn::checkpoint::load_checkpoint(
        &run.join("selected.safetensors"),
        &candle_core::Device::Cpu,
    )
    .unwrap();
    let mut selected = format!("{:?}", ckpt.metadata).into_bytes();
    for (k, t) in &ckpt.tensors {
        selected.extend(k.bytes());
        let v = t
            .flatten_all()
            .unwrap()
            .to_dtype(candle_core::DType::F64)
            .unwrap();
        for x in v.to_vec1::<f64>().unwrap() {
            selected.extend(x.to_le_bytes());
        }
    }
    serde_json::json!([
        s["mean_return"],
        s["std_return"],
        s["env_steps"],
        s["iterations"],
        s["selected"],
        s["last_policy"],
        format!("{:016x}", fnv(&selected)),
    ])
}

fn finish(mut c: Command) {
    let o = c.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Wait until the run has written at least `n` rows, then SIGKILL it (unless it has ended).
fn kill_after_rows(mut child: Child, run: &Path, n: usize) -> bool {
    let start = Instant::now();
    while rows(run) < n {
        if child.try_wait().unwrap().is_some() || start.elapsed() > Duration::from_secs(120) {
            return false;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    true
}

#[test]
fn killed_runs_resume_to_the_uninterrupted_metrics_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let expert = dir.path().join("expert.npz");
    guard_common::random_demos(&expert, 25, 40);
    let whole = dir.path().join("whole");
    finish(command(&expert, &whole));
    let (want, want_eval) = (metrics(&whole), final_eval(&whole));
    assert_eq!(want.len(), 15, "header and 14 rows");
    assert_eq!(want_eval[3], 14, "{want_eval}");

    // Kill points: just after a checkpoint (2, 4), between checkpoints (5, 9), and late (13);
    // each kill lands at a moment the process chooses, inside an iteration or a write.
    let mut killed = 0;
    for (k, at) in [2usize, 5, 9, 13].into_iter().enumerate() {
        let run = dir.path().join(format!("killed{k}"));
        let child = command(&expert, &run).spawn().unwrap();
        if kill_after_rows(child, &run, at) {
            killed += 1;
            assert!(!run.join("summary.json").exists(), "killed before the end");
            // A second kill during the resumed run, one checkpoint later.
            let child = command(&expert, &run).spawn().unwrap();
            killed += kill_after_rows(child, &run, at + 2) as usize;
        }
        finish(command(&expert, &run));
        assert_eq!(metrics(&run), want, "killed after {at} rows");
        assert_eq!(final_eval(&run), want_eval, "killed after {at} rows");
    }
    assert!(
        killed >= 4,
        "only {killed} kills landed before the run ended"
    );
}
