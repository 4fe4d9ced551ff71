//! The run entry point every front end calls (`gail::launch`): what a request resolves to,
//! what it refuses before creating anything, fixed directories and resume, and that a
//! run's thread count is its own.

use std::path::{Path, PathBuf};

use qgail_core::gail::launch::{self, ConfigSource, Event, Prepared, RunRequest, RunTarget};

// The CLI tests' tiny budget (tests/smoke_common), shared by the two crates' tests.
#[path = "../../../tests/smoke_common/mod.rs"]
mod smoke_common;

mod heuristic_expert;

/// Four episodes of a hand-written CartPole controller, saved as an expert file.
fn expert(dir: &Path) -> PathBuf {
    heuristic_expert::cartpole(dir, 4, None)
}

fn request(expert: &Path, target: RunTarget, extra: &[&str]) -> RunRequest {
    let mut sets: Vec<String> = smoke_common::TINY.iter().map(|s| s.to_string()).collect();
    sets.extend(["expert_episodes=0".into(), "policy.layers=2".into()]);
    sets.push(format!("expert={}", expert.display()));
    sets.extend(extra.iter().map(|s| s.to_string()));
    RunRequest {
        config: ConfigSource::Named("cartpole_qgail".into()),
        sets,
        seed: Some(1),
        experts_dir: None,
        target,
        tensorboard: None,
    }
}

fn metrics_without_times(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let timing = ["collect_s", "disc_s", "update_s", "eval_s", "wall_s"];
    lines
        .map(|l| {
            l.split(',')
                .zip(&header)
                .filter(|(_, h)| !timing.contains(h))
                .map(|(v, _)| v)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect()
}

#[test]
fn a_request_resolves_the_preset_and_pins_the_expert() {
    let tmp = tempfile::tempdir().unwrap();
    let e = expert(tmp.path());
    let req = request(&e, RunTarget::NewUnder(tmp.path().join("runs")), &[]);
    let Prepared::Ready(launch) = launch::prepare(&req, &mut |_| {}).unwrap() else {
        panic!("a new run is ready to train")
    };
    assert_eq!(launch.cfg.seed, 1);
    assert_eq!(launch.cfg.iterations, 2);
    assert_eq!(launch.cfg.expert, e.to_string_lossy());
    assert!(launch.cfg.expert_checksum.starts_with("fnv1a64:"));
    assert!(!launch.resume);
    let written = std::fs::read_to_string(launch.run.file("config.toml")).unwrap();
    assert!(written.contains("expert_checksum"));
    let mut rows = 0;
    let (run, summary) = launch
        .train(&mut |ev| {
            if let Event::Iteration(_) = ev {
                rows += 1
            }
        })
        .unwrap();
    assert_eq!((rows, summary.iterations), (2, 2));
    assert!(run.file("summary.json").is_file());
}

#[test]
fn bad_requests_leave_nothing_behind() {
    let tmp = tempfile::tempdir().unwrap();
    let e = expert(tmp.path());
    let out = tmp.path().join("runs");
    let err = |req: RunRequest| {
        launch::prepare(&req, &mut |_| {})
            .err()
            .unwrap()
            .to_string()
    };
    let typo = request(&e, RunTarget::NewUnder(out.clone()), &["ppo.nonsense=1"]);
    assert!(err(typo).contains("unknown config key `ppo.nonsense`"));
    let mut unknown = request(&e, RunTarget::NewUnder(out.clone()), &[]);
    unknown.config = ConfigSource::Named("no_such_preset".into());
    assert!(err(unknown).contains("no preset of that name"));
    let wrong_task = request(
        &e,
        RunTarget::NewUnder(out.clone()),
        &["env=\"Acrobot-v1\""],
    );
    assert!(err(wrong_task).contains("CartPole-v1"));
    let resume_with_sets = request(&e, RunTarget::Resume(out.clone()), &[]);
    assert!(err(resume_with_sets).contains("saved config"));
    assert!(!out.join("probe").exists());
    let made: Vec<_> = std::fs::read_dir(&out)
        .map(|d| d.collect())
        .unwrap_or_default();
    assert!(made.is_empty(), "{made:?}");
}

#[test]
fn a_fixed_directory_reports_a_finished_run_and_refuses_another_config() {
    let tmp = tempfile::tempdir().unwrap();
    let e = expert(tmp.path());
    let dir = tmp.path().join("fixed");
    let req = request(&e, RunTarget::Fixed(dir.clone()), &[]);
    let (path, first) = launch::run(&req, &mut |_| {}).unwrap();
    assert_eq!(path, dir);
    let Prepared::Finished { summary, .. } = launch::prepare(&req, &mut |_| {}).unwrap() else {
        panic!("the same request finds the finished run")
    };
    assert_eq!(summary.mean_return, first.mean_return);
    let other = request(&e, RunTarget::Fixed(dir.clone()), &["disc.lr=0.001"]);
    let msg = launch::prepare(&other, &mut |_| {})
        .err()
        .unwrap()
        .to_string();
    assert!(msg.contains("holds a run of another config"), "{msg}");
}

#[test]
fn each_run_gets_its_own_thread_count_and_the_same_result() {
    let tmp = tempfile::tempdir().unwrap();
    let e = expert(tmp.path());
    let mut dirs = Vec::new();
    for threads in [1, 2] {
        let dir = tmp.path().join(format!("t{threads}"));
        let req = request(
            &e,
            RunTarget::Fixed(dir.clone()),
            &[&format!("threads={threads}")],
        );
        let Prepared::Ready(launch) = launch::prepare(&req, &mut |_| {}).unwrap() else {
            panic!("a new run")
        };
        let mut seen = Vec::new();
        launch
            .train(&mut |ev| {
                if let Event::Iteration(_) = ev {
                    seen.push(rayon::current_num_threads())
                }
            })
            .unwrap();
        assert_eq!(seen, [threads, threads]);
        dirs.push(dir);
    }
    assert_eq!(
        metrics_without_times(&dirs[0]),
        metrics_without_times(&dirs[1])
    );
}
