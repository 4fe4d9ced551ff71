//! The run lock, through the binary: `train --resume` of a run directory that
//! another process holds fails at once naming the holder's pid and leaves the directory
//! as it was; a lock left by a dead process is taken over; a deleted `metrics.csv` is an
//! error, not a silent restart.

mod guard_common;

use std::path::{Path, PathBuf};
use std::process::Output;

use guard_common::{one_line_failure, qgail_env, stderr};
use qgail_core::envs::Action;
use qgail_core::gail::run_dir::RunDir;
use qgail_core::rl::demos::Demonstrations;
use qgail_core::rl::episodes::Episode;

fn qgail(args: &[&str]) -> Output {
    qgail_env(args, &[])
}

/// Three short CartPole episodes of alternating actions.
fn expert(path: &Path) {
    let mut env = qgail_core::tasks::make("CartPole-v1").unwrap();
    let episodes: Vec<Episode> = (0..3)
        .map(|e| {
            let mut o = env.reset(Some(e)).unwrap();
            let mut ep = Episode {
                observations: vec![],
                actions: vec![],
                rewards: vec![],
                terminated: false,
                qfi: vec![],
            };
            for t in 0..20 {
                let a = Action::Discrete(t % 2);
                ep.observations.push(o.clone());
                let s = env.step(&a).unwrap();
                ep.actions.push(a);
                ep.rewards.push(s.reward);
                o = s.observation;
                if s.terminated || s.truncated {
                    break;
                }
            }
            ep
        })
        .collect();
    Demonstrations::from_episodes("CartPole-v1", "test", Some(0), &episodes)
        .save(path)
        .unwrap();
}

fn metrics_rows(run: &Path) -> usize {
    std::fs::read_to_string(run.join("metrics.csv"))
        .unwrap()
        .lines()
        .count()
        - 1
}

fn set_iterations(run: &Path, from: usize, to: usize) {
    let p = run.join("config.toml");
    let text = std::fs::read_to_string(&p).unwrap();
    let new = text.replace(
        &format!("iterations = {from}\n"),
        &format!("iterations = {to}\n"),
    );
    assert_ne!(new, text);
    std::fs::write(p, new).unwrap();
}

#[test]
fn second_process_on_a_locked_run_fails_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let exp = dir.path().join("cp.npz");
    expert(&exp);
    let out = dir.path().join("runs");
    let mut args = vec!["train", "--config", "configs/cartpole_gail.toml", "--quiet"];
    let (o, e) = (out.to_str().unwrap(), format!("expert={}", exp.display()));
    args.extend(["--out-dir", o, "--set", &e]);
    for s in [
        "iterations=1",
        "num_envs=2",
        "steps_per_iter=64",
        "eval_every=1",
        "eval_episodes=1",
        "final_eval_episodes=1",
        "checkpoint_every=1",
        "expert_episodes=0",
        "ppo.epochs=1",
        "ppo.minibatch_size=32",
        "disc.batch_size=32",
        "disc.updates_per_iter=1",
    ] {
        args.extend(["--set", s]);
    }
    let r = qgail(&args);
    assert!(r.status.success(), "{}", stderr(&r));
    let run: PathBuf = std::fs::read_dir(&out)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    assert!(
        !run.join("run.lock").exists(),
        "released when the process ended"
    );
    let resume = || qgail(&["train", "--resume", run.to_str().unwrap(), "--quiet"]);

    // This process holds the directory: a resume stops, naming our pid, and changes nothing.
    set_iterations(&run, 1, 2);
    let held = RunDir::open(&run).unwrap();
    held.lock().unwrap();
    let before = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let pid = format!("another qgail process (pid {})", std::process::id());
    // A lock held by another process is a failure at run time: exit 1.
    one_line_failure(&resume(), 1, &[&pid]);
    assert_eq!(
        std::fs::read_to_string(run.join("metrics.csv")).unwrap(),
        before
    );
    drop(held);

    // A lock file left by a process that died is taken over.
    std::fs::write(run.join("run.lock"), "999999999\n").unwrap();
    let r = resume();
    assert!(r.status.success(), "{}", stderr(&r));
    assert_eq!(metrics_rows(&run), 2);

    // A deleted metrics.csv is an error, not a history silently started again.
    set_iterations(&run, 2, 3);
    std::fs::remove_file(run.join("metrics.csv")).unwrap();
    let missing = "metrics.csv is missing but the checkpoint is at iteration 2";
    one_line_failure(&resume(), 1, &[missing]);
}
