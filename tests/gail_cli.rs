//! `qgail train` / `qgail eval` through the binary: a smoke run of every preset for two
//! iterations, resume of an interrupted run, and one-line errors for a bad key, a type
//! mismatch and an expert file recorded on the wrong environment.

mod smoke_common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use qgail_core::envs::{Action, Space};
use qgail_core::rl::demos::{DemoActions, Demonstrations};
use rand::Rng as _;

fn qgail(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_qgail"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run qgail")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

/// Record `episodes` short episodes of random actions on `env_id` (a stand-in expert: the
/// smoke tests check plumbing, not imitation quality).
fn random_demos(env_id: &str, episodes: usize, max_len: usize, path: &Path) {
    let make = |id: &str| qgail_core::tasks::make(id).unwrap();
    let mut env = make(env_id);
    let space = env.action_space();
    let mut rng = qgail_core::rng::rng(5);
    let (mut obs, mut acts_d, mut acts_c, mut rewards, mut lengths, mut returns) = (
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
    );
    for e in 0..episodes {
        let mut o = env.reset(Some(e as u64)).unwrap();
        let (mut len, mut ret) = (0, 0.0);
        loop {
            let a = match &space {
                Space::Discrete { n } => Action::Discrete(rng.random_range(0..*n)),
                Space::Box { low, .. } => {
                    Action::Continuous(low.iter().map(|_| rng.random_range(-1.0..1.0)).collect())
                }
            };
            obs.extend(o.iter().copied());
            match &a {
                Action::Discrete(i) => acts_d.push(*i as i64),
                Action::Continuous(v) => acts_c.extend(v.iter().copied()),
            }
            let s = env.step(&a).unwrap();
            rewards.push(s.reward);
            ret += s.reward;
            len += 1;
            o = s.observation;
            if s.terminated || s.truncated || len == max_len {
                break;
            }
        }
        lengths.push(len);
        returns.push(ret);
    }
    let actions = match &space {
        Space::Discrete { .. } => DemoActions::Discrete(acts_d),
        Space::Box { low, .. } => DemoActions::Continuous {
            dim: low.len(),
            data: acts_c,
        },
    };
    let d = Demonstrations {
        env_id: env_id.into(),
        algo: "random".into(),
        seed: Some(0),
        obs_dim: env.observation_space().dim(),
        observations: obs,
        actions,
        rewards,
        episode_lengths: lengths,
        episode_returns: returns,
        qfi: None,
        terminated: None,
        truncated: None,
    };
    d.save(path).unwrap();
}

/// Settings that make any preset run two tiny iterations.
/// [`smoke_common::TINY`] plus the expert episodes this file's tests use.
fn smoke() -> impl Iterator<Item = &'static str> {
    smoke_common::TINY
        .iter()
        .copied()
        .chain(std::iter::once("expert_episodes=0"))
}

fn train(config: &str, expert: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args: Vec<String> = vec![
        "train".into(),
        "--config".into(),
        config.into(),
        "--quiet".into(),
    ];
    args.extend(["--out-dir".into(), out.to_string_lossy().to_string()]);
    args.extend(["--set".into(), format!("expert={}", expert.display())]);
    for s in smoke()
        .map(str::to_string)
        .chain(extra.iter().map(|s| s.to_string()))
    {
        args.extend(["--set".into(), s]);
    }
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    qgail(&refs)
}

/// One column of a metrics.csv text, by header name (empty cells are NaN).
fn column(csv: &str, name: &str) -> Vec<f64> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = header.iter().position(|h| *h == name).unwrap();
    lines
        .map(|l| l.split(',').nth(i).unwrap().parse().unwrap_or(f64::NAN))
        .collect()
}

fn only_run_dir(out: &Path) -> PathBuf {
    let dirs: Vec<PathBuf> = std::fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(dirs.len(), 1, "{dirs:?}");
    dirs[0].clone()
}

fn env_of(config: &str) -> String {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(config)).unwrap();
    let t: toml::Table = text.parse().unwrap();
    t["env"].as_str().unwrap().to_string()
}

#[test]
fn every_preset_trains_two_iterations_and_evaluates() {
    let dir = tempfile::tempdir().unwrap();
    let mut presets: Vec<String> =
        std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("configs"))
            .unwrap()
            .map(|e| format!("configs/{}", e.unwrap().file_name().to_string_lossy()))
            .filter(|p| p.ends_with(".toml"))
            .collect();
    presets.sort();
    assert_eq!(
        presets.len(),
        15,
        "QGAIL and GAIL for five tasks, for the two-qubit dephasing sensor and for the \
         two-parameter dephasing sensor, and the CQC sensor preset: {presets:?}"
    );
    for preset in &presets {
        let env = env_of(preset);
        let expert = dir.path().join(format!("{env}.npz"));
        if !expert.exists() {
            random_demos(&env, 3, 40, &expert);
        }
        let out = dir.path().join(preset.replace(['/', '.'], "_"));
        let o = train(preset, &expert, &out, &[]);
        assert!(o.status.success(), "{preset}: {}", stderr(&o));
        let run = only_run_dir(&out);
        let name = run.file_name().unwrap().to_string_lossy().to_string();
        let algo = if preset.contains("_gail.toml") {
            "gail"
        } else {
            "qgail"
        };
        assert!(name.starts_with(&format!("{env}__{algo}__0__")), "{name}");
        for f in [
            "config.toml",
            "metrics.csv",
            "checkpoint.safetensors",
            "summary.json",
            "learning_curve.png",
        ] {
            assert!(run.join(f).is_file(), "{preset}: no {f}");
        }
        let csv = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
        assert_eq!(csv.lines().count(), 3, "{preset}: header + 2 rows");
        let header = csv.lines().next().unwrap();
        assert!(
            header.contains("approx_kl,clip_fraction") && header.contains("grad_norm_disc"),
            "{header}"
        );
        if algo == "qgail" {
            assert!(header.contains("grad_norm_var"), "{header}");
        }
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(s["iterations"], 2);
        assert!(s["param_counts"]["disc"].as_u64().unwrap() > 0);
        // `qgail eval` with the run's own defaults replays the summary's final evaluation.
        let o = qgail(&["eval", "--run", run.to_str().unwrap()]);
        assert!(o.status.success(), "{preset}: {}", stderr(&o));
        let out = String::from_utf8_lossy(&o.stdout);
        let want = format!("mean return {:.2} ±", s["mean_return"].as_f64().unwrap());
        assert!(out.contains(&want), "{preset}: {out} lacks `{want}`");
        if env.starts_with("sensor") {
            let q = format!("mean final QFI {:.4}", s["final_qfi"].as_f64().unwrap());
            assert!(out.contains(&q), "{preset}: {out} lacks `{q}`");
        }
    }
}

/// Raise a finished smoke run's `iterations` from 2 to `n` and resume it.
fn resume_with_iterations(run: &Path, n: usize) -> Output {
    let cfg = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(cfg.contains("iterations = 2"), "{cfg}");
    std::fs::write(
        run.join("config.toml"),
        cfg.replace("iterations = 2", &format!("iterations = {n}")),
    )
    .unwrap();
    qgail(&["train", "--resume", run.to_str().unwrap(), "--quiet"])
}

#[test]
fn resume_continues_from_the_saved_iteration() {
    let dir = tempfile::tempdir().unwrap();
    let expert = dir.path().join("cp.npz");
    random_demos("CartPole-v1", 3, 60, &expert);
    let out = dir.path().join("runs");
    // An "interrupted" run: 2 of 4 iterations done, checkpoint at 2.
    let o = train("configs/cartpole_gail.toml", &expert, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let run = only_run_dir(&out);
    // Rows written after the last checkpoint (a killed run) must be replayed, not kept.
    let mut csv = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    csv.push_str("3,9999,0,,,,,,,,,,,,,0,0,0,0\n");
    std::fs::write(run.join("metrics.csv"), csv).unwrap();
    let o = resume_with_iterations(&run, 4);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let its: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(its, vec!["1", "2", "3", "4"]);
    let steps: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap())
        .collect();
    assert_eq!(steps, vec!["64", "128", "192", "256"], "env steps continue");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["iterations"], 4);

    // --set is refused with --resume; a directory without a checkpoint is refused.
    let o = qgail(&[
        "train",
        "--resume",
        run.to_str().unwrap(),
        "--set",
        "seed=3",
    ]);
    assert!(!o.status.success() && stderr(&o).contains("--resume"));
    let o = qgail(&["train", "--resume", dir.path().to_str().unwrap()]);
    assert!(
        !o.status.success() && stderr(&o).contains("not a run directory"),
        "{}",
        stderr(&o)
    );
}

fn one_error_line(o: &Output) -> String {
    assert!(!o.status.success());
    let e = stderr(o);
    assert_eq!(e.trim_end().lines().count(), 1, "one line: {e}");
    e
}

#[test]
fn bad_config_and_wrong_expert_give_one_clear_line() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let o = qgail(&[
        "train",
        "--quiet",
        "--out-dir",
        out,
        "--set",
        "ppo.clip_coeff=0.1",
    ]);
    let e = one_error_line(&o);
    assert!(e.contains("unknown config key `ppo.clip_coeff`"), "{e}");
    let o = qgail(&[
        "train",
        "--quiet",
        "--out-dir",
        out,
        "--set",
        "ppo.epochs=ten",
    ]);
    let e = one_error_line(&o);
    assert!(
        e.contains("config key `ppo.epochs`: expected an integer, got the string \"ten\""),
        "{e}"
    );
    // Per-group clipping names groups the policy has; one optimizer has no groups to name.
    for (set, says) in [
        (
            "policy.max_grad_norm_groups=[\"foo\"]",
            "config key `policy.max_grad_norm_groups`: this policy has no group `foo` (its groups: var, enc, out)",
        ),
        (
            "policy.lr_decay_single=0",
            "config key `policy.lr_decay_single`: a per-iteration decay factor must be in (0, 1]",
        ),
    ] {
        let o = qgail(&["train", "--quiet", "--out-dir", out, "--set", set]);
        assert_eq!(o.status.code(), Some(2), "{set}");
        let e = one_error_line(&o);
        assert!(e.contains(says), "{e}");
    }
    let o = qgail(&[
        "train",
        "--quiet",
        "--out-dir",
        out,
        "--set",
        "policy.single_optimizer=true",
        "--set",
        "policy.clip_value_groups=[\"var\"]",
    ]);
    let e = one_error_line(&o);
    assert!(
        e.contains("policy.single_optimizer puts every policy parameter in one group"),
        "{e}"
    );
    // Model selection chooses among the periodic evaluations, on the expert data only.
    let o = qgail(&[
        "train",
        "--quiet",
        "--out-dir",
        out,
        "--set",
        "select=expert-nll",
        "--set",
        "eval_every=0",
    ]);
    let e = one_error_line(&o);
    assert!(
        e.contains("config key `select`") && e.contains("eval_every"),
        "{e}"
    );
    let o = qgail(&[
        "train",
        "--quiet",
        "--out-dir",
        out,
        "--set",
        "select=best-return",
    ]);
    let e = one_error_line(&o);
    assert!(e.contains("`select`"), "{e}");
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "env = \"CartPole-v1\"\n[disc]\nlr = \"fast\"\n").unwrap();
    let o = qgail(&[
        "train",
        "--quiet",
        "--out-dir",
        out,
        "--config",
        bad.to_str().unwrap(),
    ]);
    let e = one_error_line(&o);
    assert!(e.contains("`disc.lr`"), "{e}");

    let expert = dir.path().join("acrobot.npz");
    random_demos("Acrobot-v1", 2, 20, &expert);
    let o = qgail(&[
        "train",
        "--quiet",
        "--out-dir",
        out,
        "--config",
        "configs/cartpole_gail.toml",
        "--set",
        &format!("expert={}", expert.display()),
    ]);
    let e = one_error_line(&o);
    assert!(
        e.contains("`Acrobot-v1`") && e.contains("`CartPole-v1`"),
        "{e}"
    );
}

#[test]
fn finite_shot_and_parameter_shift_training_run() {
    let dir = tempfile::tempdir().unwrap();
    let expert = dir.path().join("cp.npz");
    random_demos("CartPole-v1", 3, 60, &expert);
    let refused = train(
        "configs/cartpole_qgail.toml",
        &expert,
        &dir.path().join("refused"),
        &["policy.shots=64"],
    );
    assert!(!refused.status.success());
    assert!(
        stderr(&refused).contains("config key `policy.grad_method`"),
        "{}",
        stderr(&refused)
    );
    for (k, extra) in [
        &["policy.shots=64", "policy.grad_method=param-shift"][..],
        &["policy.grad_method=param-shift"][..],
    ]
    .iter()
    .enumerate()
    {
        let out = dir.path().join(format!("runs{k}"));
        let o = train("configs/cartpole_qgail.toml", &expert, &out, extra);
        assert!(o.status.success(), "{extra:?}: {}", stderr(&o));
        let cfg = std::fs::read_to_string(only_run_dir(&out).join("config.toml")).unwrap();
        let key = extra[0]
            .split('=')
            .next()
            .unwrap()
            .trim_start_matches("policy.");
        assert!(cfg.contains(key), "resolved config records {key}");
    }
}

#[test]
fn behaviour_cloning_warm_start_is_recorded_and_survives_resume() {
    let dir = tempfile::tempdir().unwrap();
    let expert = dir.path().join("mc.npz");
    // 3 episodes of 40 steps: 120 expert pairs, so 8 minibatches of 16 per epoch.
    random_demos("MountainCar-v0", 3, 40, &expert);
    let out = dir.path().join("runs");
    let extra = ["bc.epochs=2", "bc.batch_size=16", "bc.hold_iterations=1"];
    let o = train("configs/mountaincar_qgail.toml", &expert, &out, &extra);
    assert!(o.status.success(), "{}", stderr(&o));
    let run = only_run_dir(&out);
    let read = || -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap()
    };
    let bc = read()["bc"].clone();
    assert_eq!(bc["epochs"], 2, "{bc}");
    assert_eq!(bc["steps"], 16, "{bc}");
    assert!(bc["nll_before"].as_f64().unwrap() > 0.0, "{bc}");
    let acc = bc["accuracy_after"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&acc), "{bc}");
    assert!(bc["eval_return"].as_f64().unwrap() <= -1.0, "{bc}");
    // Iteration 1 is held (only value and D learn), so PPO's ratio stays exactly 1.
    let csv = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let (kl, var) = (column(&csv, "approx_kl"), column(&csv, "grad_norm_var"));
    assert_eq!((kl[0], var[0]), (0.0, 0.0), "{csv}");
    assert!(kl[1] != 0.0 && var[1] > 0.0, "{csv}");

    // A resumed run keeps the warm start's record and does not clone again.
    let o = resume_with_iterations(&run, 3);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = read();
    assert_eq!(s["iterations"], 3);
    assert_eq!(s["bc"], bc);

    // Without the warm start (the preset has one: switch it off) the summary has no `bc`
    // entry; bad values name the key.
    let out = dir.path().join("plain");
    let o = train(
        "configs/mountaincar_qgail.toml",
        &expert,
        &out,
        &["bc.epochs=0"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let s: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(only_run_dir(&out).join("summary.json")).unwrap(),
    )
    .unwrap();
    assert!(s.get("bc").is_none(), "{s}");
    let o = train(
        "configs/mountaincar_qgail.toml",
        &expert,
        &out,
        &["bc.lr_scale=0"],
    );
    let e = one_error_line(&o);
    assert!(e.contains("bc.lr_scale"), "{e}");
}

#[test]
fn grad_steps_csv_has_one_row_per_minibatch_step_and_per_group_bounds_apply() {
    let dir = tempfile::tempdir().unwrap();
    let expert = dir.path().join("cart.npz");
    random_demos("CartPole-v1", 3, 40, &expert);
    let out = dir.path().join("zz");
    let o = train(
        "configs/cartpole_qgail.toml",
        &expert,
        &out,
        &[
            "policy.entangler=zz",
            "log_grad_steps=true",
            "policy.max_grad_norm=3",
            "policy.max_grad_norm_groups=[\"ent\", \"enc\"]",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let run = only_run_dir(&out);
    let text = std::fs::read_to_string(run.join("grad_steps.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("iteration,step,var,ent,enc,out,value"));
    // Two iterations of 64 steps in minibatches of 32, one epoch: two steps each.
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let keys: Vec<(&str, &str)> = rows.iter().map(|r| (r[0], r[1])).collect();
    assert_eq!(keys, [("1", "1"), ("1", "2"), ("2", "1"), ("2", "2")]);
    for r in &rows {
        assert!(
            r[2..].iter().all(|c| c.parse::<f64>().unwrap() > 0.0),
            "{r:?}"
        );
    }
    // metrics.csv's per-iteration maximum is the largest step.
    let m = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let header: Vec<&str> = m.lines().next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "grad_norm_ent_max")
        .unwrap();
    let first: Vec<&str> = m.lines().nth(1).unwrap().split(',').collect();
    let step_max = rows[..2]
        .iter()
        .map(|r| r[3].parse::<f64>().unwrap())
        .fold(0.0, f64::max);
    assert!((first[col].parse::<f64>().unwrap() - step_max).abs() < 1e-5);

    let out = dir.path().join("single");
    let o = train(
        "configs/cartpole_qgail.toml",
        &expert,
        &out,
        &["policy.single_optimizer=true", "policy.lr_single=0.1"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let m = std::fs::read_to_string(only_run_dir(&out).join("metrics.csv")).unwrap();
    let header = m.lines().next().unwrap();
    assert!(
        header.contains("grad_norm_policy,grad_norm_policy_max"),
        "{header}"
    );
    assert!(!header.contains("grad_norm_var"), "{header}");
}

#[test]
fn select_from_keeps_the_first_iterations_out_of_the_selection() {
    // Six iterations, an evaluation after each: with `select_from = 0.5` the selected policy
    // is the one of iterations 4–6 with the lowest expert-state distance in metrics.csv.
    let dir = tempfile::tempdir().unwrap();
    let expert = dir.path().join("cp.npz");
    random_demos("CartPole-v1", 3, 40, &expert);
    let out = dir.path().join("runs");
    let extra = [
        "iterations=6",
        "select=expert-states",
        "select_from=0.5",
        "final_eval_episodes=1",
    ];
    let o = train("configs/cartpole_qgail.toml", &expert, &out, &extra);
    assert!(o.status.success(), "{}", stderr(&o));
    let run = only_run_dir(&out);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    let csv = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    let rows: Vec<(usize, f64)> = column(&csv, "iteration")
        .into_iter()
        .map(|i| i as usize)
        .zip(column(&csv, "expert_state_dist"))
        .collect();
    assert_eq!(rows.len(), 6, "{csv}");
    let best_late = rows
        .iter()
        .filter(|r| r.0 > 3)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    assert_eq!(s["selected"]["iteration"], best_late.0, "{s}\n{csv}");
    let d = s["selected"]["expert_state_dist"].as_f64().unwrap();
    assert!((d - best_late.1).abs() < 1e-6, "{s}"); // metrics.csv keeps 6 decimals
}

#[test]
fn log_tensorboard_writes_an_event_file_with_a_record_per_iteration() {
    let dir = tempfile::tempdir().unwrap();
    let expert = dir.path().join("cp.npz");
    random_demos("CartPole-v1", 3, 60, &expert);
    let out = dir.path().join("runs");
    let mut args: Vec<String> = ["train", "--config", "cartpole_gail", "--quiet"]
        .map(String::from)
        .to_vec();
    args.extend(["--log".into(), "tensorboard".into()]);
    args.extend(["--out-dir".into(), out.to_string_lossy().to_string()]);
    args.extend(["--set".into(), format!("expert={}", expert.display())]);
    for s in smoke() {
        args.extend(["--set".into(), s.to_string()]);
    }
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = qgail(&refs);
    assert!(o.status.success(), "{}", stderr(&o));
    let tb = only_run_dir(&out).join("tensorboard");
    let files: Vec<PathBuf> = std::fs::read_dir(&tb)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    let name = files[0].file_name().unwrap().to_string_lossy().to_string();
    assert!(name.starts_with("events.out.tfevents."), "{name}");
    // Records: the file version, then one per iteration (`TINY` runs 2), each framed by
    // an 8-byte length, its CRC, the data and the data's CRC.
    let bytes = std::fs::read(&files[0]).unwrap();
    let (mut at, mut n) = (0, 0);
    while at < bytes.len() {
        let len = u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()) as usize;
        at += 16 + len;
        n += 1;
    }
    assert_eq!((at, n), (bytes.len(), 3));
}
