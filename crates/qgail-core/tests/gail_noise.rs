//! Training under noise (`policy.noise`, `policy.noise_method`, `policy.shots`): a noisy run
//! is bit-reproducible from its seed with any thread count, resumes exactly after an
//! interrupt, and counts its circuit executions and shots (training and evaluation apart)
//! in `metrics.csv` and `summary.json`.

use std::path::{Path, PathBuf};

use qgail_core::gail::launch::{self, ConfigSource, Event, RunRequest, RunTarget};
use qgail_core::gail::stop::{StopFlag, StopKind};

#[path = "../../../tests/smoke_common/mod.rs"]
mod smoke_common;

mod heuristic_expert;

/// Two episodes of a hand-written CartPole controller, saved as an expert file.
fn expert(dir: &Path) -> PathBuf {
    heuristic_expert::cartpole(dir, 2, Some(100))
}

fn request(expert: &Path, dir: &Path, extra: &[&str]) -> RunRequest {
    let mut sets: Vec<String> = smoke_common::TINY.iter().map(|s| s.to_string()).collect();
    sets.extend([
        "iterations=3".into(),
        "expert_episodes=0".into(),
        "policy.layers=2".into(),
    ]);
    sets.push(format!("expert={}", expert.display()));
    sets.extend(extra.iter().map(|s| s.to_string()));
    RunRequest {
        config: ConfigSource::Named("cartpole_qgail".into()),
        sets,
        seed: Some(1),
        experts_dir: None,
        target: RunTarget::Fixed(dir.to_path_buf()),
        tensorboard: None,
    }
}

fn metrics_without_times(dir: &Path) -> (Vec<String>, Vec<String>) {
    let text = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let timing = ["collect_s", "disc_s", "update_s", "eval_s", "wall_s"];
    let rows = lines
        .map(|l| {
            l.split(',')
                .zip(&header)
                .filter(|(_, h)| !timing.contains(h))
                .map(|(v, _)| v)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect();
    (header.iter().map(|s| s.to_string()).collect(), rows)
}

fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// Train `extra` uninterrupted on one thread, and interrupted after iteration 2 and resumed
/// on two: the same metrics (timings aside) and the same final evaluation and resources.
fn same_run_interrupted_and_threaded(extra: &[&str]) -> serde_json::Value {
    let tmp = tempfile::tempdir().unwrap();
    let e = expert(tmp.path());
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let mut sa: Vec<&str> = extra.to_vec();
    sa.push("threads=1");
    launch::run(&request(&e, &a, &sa), &mut |_| {}).unwrap();
    let mut sb: Vec<&str> = extra.to_vec();
    sb.push("threads=2");
    let req = request(&e, &b, &sb);
    let stop = StopFlag::new();
    let s2 = stop.clone();
    let first = launch::run_stoppable(
        &req,
        &mut |ev| {
            if let Event::Iteration(row) = ev {
                if row.iteration == 2 {
                    s2.request(StopKind::Interrupt);
                }
            }
        },
        &stop,
    );
    assert!(first.is_err(), "the first run stops after iteration 2");
    launch::run(&req, &mut |_| {}).unwrap();
    let (ha, ra) = metrics_without_times(&a);
    let (_, rb) = metrics_without_times(&b);
    assert_eq!(ra, rb, "{extra:?}");
    assert_eq!(ra.len(), 3);
    for col in [
        "q_train_circuits",
        "q_train_shots",
        "q_eval_circuits",
        "q_eval_shots",
    ] {
        assert!(ha.iter().any(|h| h == col), "{col} in {ha:?}");
    }
    let (qa, qb) = (summary(&a), summary(&b));
    assert_eq!(qa["mean_return"], qb["mean_return"]);
    assert_eq!(qa["quantum"], qb["quantum"]);
    qa["quantum"].clone()
}

#[test]
fn exact_noisy_training_resumes_exactly_and_counts_its_circuits() {
    let q = same_run_interrupted_and_threaded(&["policy.noise=\"depolarizing:0.01,readout:0.02\""]);
    assert_eq!(q["noise"], "depolarizing:0.01,readout:0.02");
    assert_eq!(q["noise_method"], "density-matrix");
    assert_eq!(q["train_shots"], 0);
    // Three iterations of 64 rollout steps at least, each one execution.
    assert!(q["train_circuits"].as_u64().unwrap() >= 3 * 64, "{q}");
    assert!(q["eval_circuits"].as_u64().unwrap() > 0, "{q}");
    // What the exact sweep stood in for: the shifted executions of every gradient row.
    assert!(q["train_shortcut_circuits"].as_u64().unwrap() > 0, "{q}");
}

/// `budget_circuits`: the run stops after the first iteration whose device executions
/// (training, the shortcut's, periodic evaluations) reach the budget, says so, and is a
/// finished run of its config (opening it again trains nothing).
#[test]
fn a_device_budget_stops_the_run_at_the_first_iteration_that_reaches_it() {
    let dir = tempfile::tempdir().unwrap();
    let exp = expert(dir.path());
    let noise = "policy.noise=\"depolarizing:0.01\"";
    let free = dir.path().join("free");
    launch::run(&request(&exp, &free, &[noise]), &mut |_| {}).unwrap();
    let (head, _) = metrics_without_times(&free);
    let text = std::fs::read_to_string(free.join("metrics.csv")).unwrap();
    let col = |n: &str| head.iter().position(|h| h == n).unwrap();
    let cols = [
        col("q_train_circuits"),
        col("q_train_shortcut_circuits"),
        col("q_eval_circuits"),
    ];
    let spent: Vec<u64> = text
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            cols.iter()
                .map(|&c| v[c].parse::<f64>().unwrap() as u64)
                .sum()
        })
        .collect();
    assert_eq!(spent.len(), 3);
    // A budget just above the first iteration's spending stops the run after the second.
    let budget = format!("budget_circuits={}", spent[0] + 1);
    let capped = dir.path().join("capped");
    let req = request(&exp, &capped, &[noise, &budget]);
    let (_, s) = launch::run(&req, &mut |_| {}).unwrap();
    assert_eq!(s.iterations, 2);
    assert!(s.stopped_at_budget && !s.stopped_early);
    let again = launch::run(&req, &mut |_| {}).unwrap().1;
    assert_eq!(
        again.wall_seconds, s.wall_seconds,
        "a finished run is not trained again"
    );
    let none =
        qgail_core::gail::config::GailConfig::from_toml_str("", "t", &["budget_circuits=5".into()])
            .unwrap_err();
    assert!(none.to_string().contains("budget_circuits"), "{none}");
}

#[test]
fn shot_parameter_shift_training_resumes_exactly_and_counts_its_shots() {
    let q = same_run_interrupted_and_threaded(&[
        "policy.noise=\"depolarizing:0.01/0.02,amplitude-damping:0.005\"",
        "policy.noise_method=\"parameter-shift\"",
        "policy.shots=50",
    ]);
    assert_eq!(q["noise_method"], "parameter-shift");
    assert_eq!(q["shots"], 50);
    let (c, s) = (
        q["train_circuits"].as_u64().unwrap(),
        q["train_shots"].as_u64().unwrap(),
    );
    // One measurement basis (ZZZZ): 50 shots per execution.
    assert_eq!(s, 50 * c);
    assert_eq!(
        q["eval_shots"].as_u64().unwrap(),
        50 * q["eval_circuits"].as_u64().unwrap()
    );
}

#[test]
fn a_reopened_shot_run_replays_its_final_evaluation() {
    use qgail_core::gail::run::evaluate_seeded;
    use qgail_core::gail::trained::{final_eval_seed, TrainedRun};
    let tmp = tempfile::tempdir().unwrap();
    let e = expert(tmp.path());
    let a = tmp.path().join("a");
    // The last policy: its evaluation follows the training's own noisy calls.
    let sets = [
        "select=last",
        "iterations=1",
        "policy.noise=\"depolarizing:0.01\"",
        "policy.noise_method=\"parameter-shift\"",
        "policy.shots=5",
    ];
    let (_, s) = launch::run(&request(&e, &a, &sets), &mut |_| {}).unwrap();
    let run = TrainedRun::open(&a).unwrap();
    let ev = evaluate_seeded(
        &run.cfg,
        run.policy.as_ref(),
        run.cfg.final_eval_episodes,
        final_eval_seed(&run.cfg),
        run.cfg.eval_deterministic,
    )
    .unwrap();
    assert_eq!(qgail_core::rl::episodes::mean_return(&ev), s.mean_return);
}

#[test]
fn a_noiseless_run_has_no_quantum_columns() {
    let tmp = tempfile::tempdir().unwrap();
    let e = expert(tmp.path());
    let a = tmp.path().join("a");
    launch::run(&request(&e, &a, &["iterations=1"]), &mut |_| {}).unwrap();
    let (h, _) = metrics_without_times(&a);
    assert!(!h.iter().any(|c| c.starts_with("q_")), "{h:?}");
    assert!(summary(&a).get("quantum").is_none());
}

#[test]
fn a_finetuned_run_starts_from_its_parent_and_records_it() {
    use qgail_core::gail::finetune::{self, FinetuneRequest};
    use qgail_core::gail::run_dir::{config_hash, RunDir};
    let tmp = tempfile::tempdir().unwrap();
    let e = expert(tmp.path());
    let parent = tmp.path().join("parent");
    launch::run(&request(&e, &parent, &["iterations=2"]), &mut |_| {}).unwrap();
    let mut req = FinetuneRequest::new(&parent, "depolarizing:0.02,readout:0.01");
    req.iterations = 1;
    req.out = Some(tmp.path().join("child"));
    let (child, s) = finetune::finetune(&req, &mut |_| {}).unwrap();
    let p = s.parent.expect("the summary names its parent");
    let parent_run = RunDir::open(&parent).unwrap();
    let pcfg = parent_run.read_config().unwrap();
    assert_eq!(p.config_hash, config_hash(&pcfg).unwrap());
    let reported = parent_run.read_summary().unwrap();
    assert_eq!(p.checkpoint, reported.checkpoint);
    let want = reported.selected.as_ref().map_or(2, |s| s.iteration);
    assert_eq!(p.iteration, want);
    assert_eq!(
        std::path::PathBuf::from(&p.run),
        std::fs::canonicalize(&parent).unwrap()
    );
    assert!(child.join("parent.json").is_file());
    let q = s.quantum.expect("a noisy run reports its resources");
    assert!(q.train_circuits > 0 && q.eval_circuits > 0);
    assert_eq!(s.iterations, 1);
    // The value network moved by one iteration of Adam steps from the parent's, not from a
    // fresh initialisation.
    let child_run = RunDir::open(&child).unwrap();
    let w = |r: &RunDir| {
        let (c, _) = r.load_checkpoint().unwrap();
        let t = c.get("critic.layer0.weight").unwrap().clone();
        t.flatten_all().unwrap().to_vec1::<f32>().unwrap()
    };
    let (a, b) = (w(&parent_run), w(&child_run));
    let diff = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max);
    assert!(diff < 0.02, "the child's value net moved by {diff}");
    // A second fine-tune into the same directory is refused; an MLP run cannot be tuned.
    let err = finetune::finetune(&req, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(err.contains("already holds a run"), "{err}");
}
