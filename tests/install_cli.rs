//! `qgail` as an installed tool: the built binary run from an empty temporary directory,
//! with HOME (and so the default experts cache) in another temporary directory, as a user
//! would after `cargo install --path .`. The presets are built in (`presets`, `presets show`,
//! `train --config NAME`), the expert is recorded once into the cache and reused, a preset
//! written out with `show` trains exactly as the built-in one, and a resumed run refuses an
//! expert whose checksum changed.

mod smoke_common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use qgail_core::gail::run_dir::{read_metrics, RunDir};

/// Settings that make the CartPole preset train two tiny iterations (the expert is real:
/// the preset's PPO, recorded into the cache on first use).
/// [`smoke_common::TINY`] plus the expert episodes this file's tests use.
fn short() -> impl Iterator<Item = &'static str> {
    smoke_common::TINY
        .iter()
        .copied()
        .chain(std::iter::once("expert_episodes=5"))
}

/// An empty working directory and a separate HOME.
struct Sandbox {
    work: tempfile::TempDir,
    home: tempfile::TempDir,
}

impl Sandbox {
    fn new() -> Self {
        Self {
            work: tempfile::tempdir().unwrap(),
            home: tempfile::tempdir().unwrap(),
        }
    }

    /// `qgail ARGS` in the working directory, with no experts setting but HOME's.
    fn cmd(&self, args: &[&str]) -> Command {
        let mut c = Command::new(env!("CARGO_BIN_EXE_qgail"));
        c.args(args)
            .current_dir(self.work.path())
            .env("HOME", self.home.path())
            .env_remove("XDG_DATA_HOME")
            .env_remove("QGAIL_EXPERTS")
            .env("RAYON_NUM_THREADS", "2");
        c
    }

    fn run(&self, args: &[&str]) -> Output {
        self.cmd(args).output().expect("run qgail")
    }

    /// `qgail train ARGS --set SHORT… --out-dir OUT`, which must succeed; its run directory.
    fn train(&self, cmd: Command, out: &str) -> (PathBuf, String) {
        let mut cmd = cmd;
        for s in short() {
            cmd.args(["--set", s]);
        }
        let o = cmd.args(["--out-dir", out]).output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let dirs: Vec<PathBuf> = std::fs::read_dir(self.work.path().join(out))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        assert_eq!(dirs.len(), 1, "{dirs:?}");
        (dirs[0].clone(), stderr(&o))
    }
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Exit 2 (a usage or config error) and one line on stderr.
fn one_error_line(o: &Output) -> String {
    one_failure_line(o, 2)
}

/// Exit `code` and one line on stderr.
fn one_failure_line(o: &Output, code: i32) -> String {
    assert_eq!(o.status.code(), Some(code), "{}", stderr(o));
    let e = stderr(o);
    assert_eq!(e.trim_end().lines().count(), 1, "one line: {e}");
    e
}

/// `metrics.csv` without the wall-time columns (`wall_s`, `collect_s`, … `eval_s`), each
/// value as its bits so that NaN (not evaluated) compares equal to NaN.
fn metrics_without_times(run: &Path) -> Vec<(String, Vec<u64>)> {
    let (names, rows) = read_metrics(&RunDir::open(run).unwrap()).unwrap();
    assert_eq!(rows.len(), 2, "two iterations");
    names
        .iter()
        .enumerate()
        .filter(|(_, n)| !n.ends_with("_s"))
        .map(|(j, n)| (n.clone(), rows.iter().map(|r| r[j].to_bits()).collect()))
        .collect()
}

fn config_key(run: &Path, key: &str) -> String {
    let t: toml::Table = std::fs::read_to_string(run.join("config.toml"))
        .unwrap()
        .parse()
        .unwrap();
    t[key].as_str().unwrap().to_string()
}

#[test]
fn presets_are_listed_and_shown_from_any_directory() {
    let s = Sandbox::new();
    let o = s.run(&["presets"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let list = stdout(&o);
    for p in qgail_core::presets::PRESETS {
        let line = list
            .lines()
            .find(|l| l.split_whitespace().next() == Some(p.name))
            .unwrap_or_else(|| panic!("{} not listed:\n{list}", p.name));
        let env = p.key("env").unwrap();
        let algo = p.key("algo").unwrap();
        let fields: Vec<&str> = line.split_whitespace().collect();
        let at = if p.name == qgail_core::presets::DEFAULT {
            assert_eq!(fields[1], "*", "{line}");
            2
        } else {
            1
        };
        assert_eq!((fields[at], fields[at + 1]), (env.as_str(), algo.as_str()));
        assert!(line.ends_with(p.summary()) && p.summary().contains("measured: "));

        let o = s.run(&["presets", "show", p.name]);
        assert!(o.status.success(), "{}", stderr(&o));
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("configs/{}.toml", p.name));
        assert_eq!(stdout(&o), std::fs::read_to_string(file).unwrap());
    }
    assert_eq!(
        list.lines().filter(|l| l.contains("measured: ")).count(),
        qgail_core::presets::PRESETS.len()
    );
    // The listing says where experts go: by default under HOME (the XDG rule on Linux)…
    if cfg!(target_os = "linux") {
        let cache = s.home.path().join(".local/share/qgail/experts");
        assert!(list.contains(&cache.display().to_string()), "{list}");
    }
    // … or where QGAIL_EXPERTS says.
    let other = s.work.path().join("elsewhere");
    let o = s
        .cmd(&["presets"])
        .env("QGAIL_EXPERTS", &other)
        .output()
        .unwrap();
    assert!(stdout(&o).contains(&other.display().to_string()));

    // Unknown names and a preset path that only exists in the repository: one clear line.
    let o = s.run(&["presets", "show", "nope"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("cartpole_qgail"), "{}", stderr(&o));
    let e = one_error_line(&s.run(&["train", "--config", "nope"]));
    assert!(
        e.contains("no preset of that name") && e.contains("acrobot_gail"),
        "{e}"
    );
    let e = one_error_line(&s.run(&["train", "--config", "configs/acrobot_qgail.toml"]));
    assert!(
        e.contains("cannot read config configs/acrobot_qgail.toml")
            && e.contains("the built-in preset is named `acrobot_qgail`"),
        "{e}"
    );
    let left: Vec<_> = std::fs::read_dir(s.work.path()).unwrap().collect();
    assert!(
        left.is_empty(),
        "nothing written into the working directory: {left:?}"
    );
}

#[test]
fn completions_come_from_the_clap_definition() {
    let s = Sandbox::new();
    for (shell, marker) in [
        ("bash", "complete -F"),
        ("zsh", "#compdef qgail"),
        ("fish", "complete -c qgail"),
    ] {
        let o = s.run(&["completions", shell]);
        assert!(o.status.success(), "{shell}: {}", stderr(&o));
        let script = stdout(&o);
        assert!(script.contains(marker), "{shell}: {script}");
        for word in ["presets", "experts-dir", "completions"] {
            assert!(script.contains(word), "{shell} script lacks {word}");
        }
        // bash and zsh complete `presets show NAME` too (clap_complete's fish script leaves
        // positional values out).
        if shell != "fish" {
            assert!(script.contains("sensor_emission_gail"), "{shell}: {script}");
        }
    }
    assert_eq!(s.run(&["completions", "tcsh"]).status.code(), Some(2));
}

#[test]
fn train_in_an_empty_directory_records_the_expert_once_and_reuses_it() {
    let s = Sandbox::new();
    // 1. `qgail train` with no --config: the default preset, its expert recorded into the
    //    default cache.
    let (first, log) = s.train(s.cmd(&["train"]), "runs_default");
    assert!(
        log.contains("recording the ppo expert (seed 0) into"),
        "{log}"
    );
    let expert = PathBuf::from(config_key(&first, "expert"));
    assert_eq!(
        expert.file_name().unwrap().to_str(),
        Some("CartPole-v1__ppo__0.npz")
    );
    if cfg!(target_os = "linux") {
        let cache = s.home.path().join(".local/share/qgail/experts");
        assert_eq!(expert.parent(), Some(cache.as_path()));
    }
    assert!(expert.is_file() && expert.with_extension("json").is_file());
    let checksum = config_key(&first, "expert_checksum");
    assert!(
        checksum.starts_with("fnv1a64:") && checksum.len() == 24,
        "{checksum}"
    );
    let recorded_at = std::fs::metadata(&expert).unwrap().modified().unwrap();
    let entries = |dir: &Path| std::fs::read_dir(dir).unwrap().count();
    let cache_files = entries(expert.parent().unwrap());

    // 2. The preset written out with `presets show` and read back as a file: the same run,
    //    from the cached expert.
    let o = s.run(&["presets", "show", "cartpole_qgail"]);
    std::fs::write(s.work.path().join("mine.toml"), o.stdout).unwrap();
    let (second, log) = s.train(s.cmd(&["train", "--config", "mine.toml"]), "runs_file");
    assert!(!log.contains("recording"), "{log}");
    assert_eq!(
        metrics_without_times(&first),
        metrics_without_times(&second)
    );
    let config = |run: &Path| std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert_eq!(config(&first), config(&second));

    // 3. By name, with the cache named by --experts-dir, which wins over QGAIL_EXPERTS.
    let dir = expert.parent().unwrap().to_str().unwrap();
    let mut cmd = s.cmd(&["train", "--config", "cartpole_qgail", "--experts-dir", dir]);
    cmd.env("QGAIL_EXPERTS", s.work.path().join("unused"));
    let (third, log) = s.train(cmd, "runs_name");
    assert!(!log.contains("recording"), "{log}");
    assert_eq!(metrics_without_times(&first), metrics_without_times(&third));
    assert!(!s.work.path().join("unused").exists());
    assert_eq!(
        std::fs::metadata(&expert).unwrap().modified().unwrap(),
        recorded_at
    );
    assert_eq!(entries(expert.parent().unwrap()), cache_files);

    // 4. Resume (from another directory): a changed checksum is refused, the recorded one
    //    continues the run.
    let cfg = config(&first);
    let longer = cfg.replace("iterations = 2", "iterations = 3");
    std::fs::write(
        first.join("config.toml"),
        longer.replace(&checksum, "fnv1a64:0123456789abcdef"),
    )
    .unwrap();
    let run = first.to_str().unwrap();
    let resume = || {
        let mut c = s.cmd(&["train", "--resume", run, "--quiet"]);
        c.current_dir(s.home.path()).output().unwrap()
    };
    // A changed expert is a failure at run time (exit 1).
    let e = one_failure_line(&resume(), 1);
    assert!(e.contains("changed since this config pinned it"), "{e}");
    std::fs::write(first.join("config.toml"), &longer).unwrap();
    let o = resume();
    assert!(o.status.success(), "{}", stderr(&o));
    let (_, rows) = read_metrics(&RunDir::open(&first).unwrap()).unwrap();
    assert_eq!(rows.len(), 3);

    // 5. `--run-dir` (what `qgail reproduce` runs): its config, expert pinned, equals the
    //    second time's, so the finished run is reported and left alone.
    let fixed = s.work.path().join("fixed");
    let fixed_run = || {
        let mut c = s.cmd(&["train", "--quiet", "--run-dir", fixed.to_str().unwrap()]);
        for set in short() {
            c.args(["--set", set]);
        }
        c.output().unwrap()
    };
    let o = fixed_run();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(config_key(&fixed, "expert_checksum"), checksum);
    let o = fixed_run();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("finished before"), "{}", stdout(&o));
}

#[test]
fn reproduce_and_params_use_the_built_in_presets_from_any_directory() {
    let s = Sandbox::new();
    let o = s.run(&["params"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("CartPole-v1"), "{}", stdout(&o));
    let o = s.run(&["reproduce", "all", "--plan"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let plan = stdout(&o);
    assert!(plan.contains(" --config cartpole_qgail "), "{plan}");
    assert!(!plan.contains("configs/"), "{plan}");
    // A study that trains nothing: figure 5 from the compiled-in presets.
    let o = s.run(&["reproduce", "fig5", "--out", "study"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let png = std::fs::read(s.work.path().join("study/figures/fig5.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG") && png.ends_with(b"IEND\xae\x42\x60\x82"));
    // `--configs` still reads a folder; one without the presets is a config error (exit 2).
    let e = one_error_line(&s.run(&["params", "--configs", "nowhere"]));
    assert!(e.contains("cannot read config nowhere/"), "{e}");
}
