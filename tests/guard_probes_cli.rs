//! Runs that never lie, through the binary: closed and full standard output, seeds that do
//! not fit a config, thread counts from the environment, non-finite keys, and bounds on
//! shots and trajectories; each is refused with one line naming what to fix, or ends quietly
//! where a Unix tool would (a closed pipe).

mod guard_common;

use std::process::{Command, Stdio};

use guard_common::{one_line_error, one_line_failure, qgail_env, stderr};

fn qgail(args: &[&str]) -> std::process::Output {
    qgail_env(args, &[])
}

#[cfg(target_os = "linux")]
#[test]
fn a_closed_pipe_ends_quietly_and_a_full_stdout_is_one_line_naming_stdout() {
    use std::io::Read as _;
    use std::os::unix::process::ExitStatusExt as _;
    // `qgail params | head -c 1`: the reader closes its end after one byte.
    let mut child = Command::new(env!("CARGO_BIN_EXE_qgail"))
        .args(["reproduce", "all", "--plan"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 1];
    child.stdout.take().unwrap().read_exact(&mut first).unwrap();
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        out.status.success() || out.status.signal() == Some(libc_sigpipe()),
        "{:?} {err}",
        out.status
    );
    for args in [
        &["presets"][..],
        &["env", "list"][..],
        &["params"][..],
        &["reproduce", "fig4", "--plan"][..],
        &["completions", "bash"][..],
    ] {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_qgail"))
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(full)
            .output()
            .unwrap();
        let err = stderr(&o);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(!o.status.success(), "{args:?}");
        assert!(err.contains("stdout"), "{args:?}: {err}");
    }
}

#[cfg(target_os = "linux")]
fn libc_sigpipe() -> i32 {
    13
}

#[test]
fn seeds_above_the_largest_toml_integer_are_refused_before_any_work() {
    let big = "18446744073709551615";
    for args in [
        &["train", "--seed", big][..],
        &[
            "expert",
            "--env",
            "CartPole-v1",
            "--algo",
            "ppo",
            "--out",
            "/tmp/x.npz",
            "--seed",
            big,
        ][..],
        &["reproduce", "fig4", "--plan", "--seeds", big][..],
        &[
            "sensor",
            "grape",
            "--noise",
            "dephasing",
            "--out",
            "/tmp/g.csv",
            "--seed",
            big,
        ][..],
    ] {
        let o = qgail(args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("largest seed 9223372036854775807"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn rayon_num_threads_is_bounded_like_the_threads_key() {
    let o = qgail_env(
        &["env", "list"],
        &[("RAYON_NUM_THREADS", "100000"), ("QGAIL_MAX_THREADS", "64")],
    );
    one_line_error(&o, &["RAYON_NUM_THREADS = 100000", "limit of 64 threads"]);
}

#[test]
fn non_finite_and_out_of_range_keys_name_the_key_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    for (set, key) in [
        ("target=inf", "target"),
        ("target=nan", "target"),
        ("policy.clip_value=nan", "policy.clip_value"),
        ("policy.clip_value=-1", "policy.clip_value"),
        ("policy.max_grad_norm=nan", "policy.max_grad_norm"),
        ("value.max_grad_norm=nan", "value.max_grad_norm"),
        ("disc.logit_clip=nan", "disc.logit_clip"),
        ("policy.out_init=1e30", "policy.out_init"),
        ("policy.beta=1e300", "policy.beta"),
        ("policy.log_std_init=1000", "policy.log_std_init"),
        (
            "policy.input_scale=[1e300, 1.0, 1.0, 1.0]",
            "policy.input_scale",
        ),
    ] {
        let o = qgail(&["train", "--out-dir", out, "--set", set]);
        one_line_error(&o, &[&format!("config key `{key}`")]);
    }
    let made: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert!(made.is_empty(), "{made:?}");
}

#[test]
fn resume_refuses_a_config_seed_or_overrides() {
    for extra in [
        &["--config", "cartpole_gail"][..],
        &["--seed", "3"][..],
        &["--set", "iterations=3"][..],
    ] {
        let mut args = vec!["train", "--resume", "/nonexistent"];
        args.extend(extra);
        let o = qgail(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains("cannot be used with"), "{extra:?}: {err}");
    }
}

/// `qgail train` of a tiny CartPole QGAIL run into `run` against 10 random expert episodes
/// written into `dir`, with `extra` overrides; `quiet` adds `--quiet`.
fn tiny_train(
    dir: &std::path::Path,
    run: &std::path::Path,
    quiet: bool,
    extra: &[&str],
) -> std::process::Output {
    let expert = dir.join("expert.npz");
    guard_common::random_demos(&expert, 20, 10);
    let mut args: Vec<String> = ["train", "--config", "cartpole_qgail", "--run-dir"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    args.push(run.to_string_lossy().into());
    if quiet {
        args.push("--quiet".into());
    }
    let sets = [
        "expert_episodes=0",
        "num_envs=2",
        "steps_per_iter=64",
        "eval_every=1",
        "eval_episodes=1",
        "final_eval_episodes=2",
        "ppo.epochs=1",
        "ppo.minibatch_size=32",
        "disc.batch_size=32",
    ];
    args.extend(["--set".into(), format!("expert={}", expert.display())]);
    for s in sets.iter().chain(extra) {
        args.extend(["--set".into(), s.to_string()]);
    }
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    qgail(&refs)
}

#[test]
fn a_run_that_reports_its_selected_policy_never_falls_back_to_the_last_one() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let o = tiny_train(
        dir.path(),
        &run,
        true,
        &["iterations=2", "select=expert-states"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let run_s = run.to_str().unwrap();
    assert!(qgail(&["eval", "--run", run_s, "--episodes", "1"])
        .status
        .success());
    std::fs::remove_file(run.join("selected.safetensors")).unwrap();
    let o = qgail(&["eval", "--run", run_s, "--episodes", "1"]);
    one_line_failure(
        &o,
        1,
        &[
            "reports the selected policy",
            "selected.safetensors is missing",
        ],
    );
}

#[test]
fn noise_study_checks_its_output_before_the_study() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    let jpg = dir.path().join("x.jpg");
    for out in [d, jpg.to_str().unwrap()] {
        // The run does not exist either: the output is checked first.
        let o = qgail(&["noise-study", "--run", "/nonexistent", "--out", out]);
        one_line_error(&o, &["--out", "ending in .png"]);
    }
}

#[test]
fn without_a_terminal_training_prints_a_line_per_iteration() {
    let dir = tempfile::tempdir().unwrap();
    // The test's stderr is a pipe, not a terminal.
    let o = tiny_train(
        dir.path(),
        &dir.path().join("run"),
        false,
        &["iterations=3"],
    );
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    let lines: Vec<&str> = err.lines().filter(|l| l.contains("/3 eval ")).collect();
    assert_eq!(lines.len(), 3, "{err}");
    assert!(lines[0].starts_with("CartPole-v1 qgail 1/3 eval "), "{err}");
}
