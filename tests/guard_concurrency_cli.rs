//! Concurrent writers, through the binary: a `qgail train` that needs an expert another
//! process is recording waits for it and then uses that file (it never records the expert
//! a second time, nor into the same file at once); two trainings that need the same missing
//! expert at the same moment both succeed on one recording; a second `qgail reproduce` on a
//! study another process holds stops at once, naming it, and leaves the study alone.

#![cfg(unix)]

mod guard_common;
mod smoke_common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use guard_common::{one_line_failure, random_demos, stderr};
use qgail_core::gail::run_dir::RunLock;

/// `qgail train --config CONFIG --run-dir RUN --experts-dir CACHE` at the tiny budget.
fn train(config: &str, cache: &Path, run: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_qgail"));
    c.args(["train", "--config", config, "--run-dir"])
        .arg(run)
        .arg("--experts-dir")
        .arg(cache)
        .current_dir(cache.parent().unwrap())
        .env("RAYON_NUM_THREADS", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    for s in smoke_common::TINY.iter().chain(extra) {
        c.args(["--set", s]);
    }
    c
}

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The expert checksum a run's `config.toml` pins.
fn pinned(run: &Path) -> String {
    let text = std::fs::read_to_string(run.join("config.toml")).unwrap();
    let table: toml::Table = text.parse().unwrap();
    table["expert_checksum"].as_str().unwrap().to_string()
}

#[test]
fn a_training_waits_for_the_process_recording_its_expert_and_then_uses_that_file() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("experts");
    std::fs::create_dir(&cache).unwrap();
    let npz = cache.join("CartPole-v1__ppo__0.npz");
    // This test is "the other process": it holds the recording's lock.
    let lock = RunLock::acquire_file(&cache.join("CartPole-v1__ppo__0.npz.lock"), "test").unwrap();
    let mut child = train(
        "cartpole_qgail",
        &cache,
        &dir.path().join("run"),
        &["expert_episodes=0"],
    )
    .spawn()
    .unwrap();
    std::thread::sleep(Duration::from_secs(2));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the training must wait for the lock"
    );
    assert!(
        !npz.exists(),
        "nothing is recorded while another process records"
    );
    // The other process finishes its recording (written atomically) and lets go.
    random_demos(&npz, 20, 10);
    let recorded = std::fs::read(&npz).unwrap();
    drop(lock);
    let o = child.wait_with_output().unwrap();
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains(&format!(
            "waiting for another qgail process (pid {})",
            std::process::id()
        )),
        "{err}"
    );
    assert_eq!(
        std::fs::read(&npz).unwrap(),
        recorded,
        "the file the other process recorded is used as it is"
    );
    assert_eq!(names(&cache), ["CartPole-v1__ppo__0.npz"]);
}

#[test]
fn two_trainings_that_need_the_same_missing_expert_record_it_once() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("experts");
    let extra = ["bc.epochs=0", "expert_episodes=0"];
    let t0 = Instant::now();
    let children: Vec<_> = ["a", "b"]
        .iter()
        .map(|r| {
            train(
                "sensor_dephasing_qgail",
                &cache,
                &dir.path().join(r),
                &extra,
            )
            .spawn()
            .unwrap()
        })
        .collect();
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
    }
    eprintln!("two trainings in {:.1} s", t0.elapsed().as_secs_f64());
    // One recording: its two files, no lock and no temporary file left behind, and both
    // runs pin the same file.
    assert_eq!(
        names(&cache),
        [
            "sensor-dephasing__grape__0.json",
            "sensor-dephasing__grape__0.npz"
        ]
    );
    assert_eq!(pinned(&dir.path().join("a")), pinned(&dir.path().join("b")));
}

#[test]
fn a_second_reproduce_on_a_held_study_stops_at_once_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("study");
    std::fs::create_dir(&study).unwrap();
    let lock = RunLock::acquire_file(&study.join("study.lock"), "test").unwrap();
    let reproduce = || {
        Command::new(env!("CARGO_BIN_EXE_qgail"))
            .args(["reproduce", "fig5", "--out"])
            .arg(&study)
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let o = reproduce();
    one_line_failure(
        &o,
        1,
        &[&format!(
            "the study {} is in use: another qgail process (pid {})",
            study.display(),
            std::process::id()
        )],
    );
    assert_eq!(names(&study), ["study.lock"], "the study is left alone");
    drop(lock);
    let o = reproduce();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(study.join("figures/fig5.png").is_file());
    assert!(!study.join("study.lock").exists(), "released at the end");
}
