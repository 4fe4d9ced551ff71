//! `qgail reproduce` end to end at a toy budget (two iterations, one seed): figure 4 trains its
//! eight sensor runs (per sensor, the two presets and their headline cells on the paper's
//! Algorithm 1) and draws the figure, a second invocation reuses every run, `--collect`
//! from another folder draws the same figure, and `results.md` from those runs fills the
//! sensor rows with numbers and says "no data" (never a number or NaN) where runs are missing.
//! Runs in a temporary directory with its own expert cache (`QGAIL_EXPERTS`), where the GRAPE
//! experts are recorded and toy A3C+PPO ones ([`reproduce_common`]).

use std::path::Path;
use std::process::Output;

mod reproduce_common;

/// `qgail reproduce ARGS --quick --iterations 2 --seeds 100 --jobs 2 --configs CONFIGS` in
/// `cwd`, with its own experts cache, whatever its exit status.
fn reproduce_with(cwd: &Path, args: &[&str], configs: &Path) -> Output {
    reproduce_common::record_toy_paper_experts(&cwd.join("experts"));
    std::process::Command::new(env!("CARGO_BIN_EXE_qgail"))
        .current_dir(cwd)
        .arg("reproduce")
        .args(args)
        .args([
            "--quick",
            "--iterations",
            "2",
            "--seeds",
            "100",
            "--jobs",
            "2",
        ])
        .arg("--configs")
        .arg(configs)
        .env("RAYON_NUM_THREADS", "1")
        .env("QGAIL_EXPERTS", cwd.join("experts"))
        .output()
        .unwrap()
}

/// [`reproduce_with`] on the repository's presets; it must succeed.
fn reproduce(cwd: &Path, args: &[&str]) -> Output {
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    let o = reproduce_with(cwd, args, &configs);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

/// [`reproduce_with`] that must fail; its stderr.
fn reproduce_fails(cwd: &Path, args: &[&str], configs: &Path) -> String {
    let o = reproduce_with(cwd, args, configs);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(!o.status.success(), "{args:?}: {err}");
    err
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).to_string()
}

#[test]
fn figure_4_trains_reuses_collects_and_the_claims_table_never_invents_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let cwd = dir.path();
    let o = reproduce(cwd, &["fig4", "--out", "st"]);
    assert!(stdout(&o).contains("8 jobs trained"), "{}", stdout(&o));
    let runs: Vec<String> = std::fs::read_dir(cwd.join("st/runs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    assert_eq!(runs.len(), 8, "{runs:?}");
    assert!(
        runs.iter()
            .any(|r| r == "sensor_dephasing_qgail__T5-L1-fixed__s100")
            && runs
                .iter()
                .any(|r| r == "sensor_dephasing_gail__paper__s100"),
        "{runs:?}"
    );
    for r in &runs {
        let s = std::fs::read_to_string(cwd.join("st/runs").join(r).join("summary.json"));
        let s: serde_json::Value = serde_json::from_str(&s.unwrap()).unwrap();
        assert_eq!(s["iterations"], 2, "{r}");
        let qfi = s["final_qfi"].as_f64().unwrap();
        assert!(
            qfi > 0.0 && qfi < 16.2,
            "{r}: a QFI below the GRAPE optimum, got {qfi}"
        );
    }
    let fig = std::fs::read(cwd.join("st/figures/fig4.png")).unwrap();
    assert_eq!(&fig[1..4], b"PNG");

    let o = reproduce(cwd, &["fig4", "--out", "st"]);
    assert!(stdout(&o).contains("0 jobs trained"), "{}", stdout(&o));
    assert!(stdout(&o).contains("8 reused"), "{}", stdout(&o));

    reproduce(cwd, &["fig4", "--out", "drawn", "--collect", "st"]);
    assert_eq!(
        std::fs::read(cwd.join("drawn/figures/fig4.png")).unwrap(),
        fig
    );

    // A changed preset's runs are never reused: its jobs run again, and `train --run-dir`
    // refuses the directories that hold the old config, naming them.
    let configs = cwd.join("configs");
    std::fs::create_dir(&configs).unwrap();
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    for e in std::fs::read_dir(&repo).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, configs.join(p.file_name().unwrap())).unwrap();
    }
    let changed = configs.join("sensor_emission_gail.toml");
    let text = std::fs::read_to_string(&changed).unwrap();
    assert!(!text.contains("max_grad_norm = 0.25"));
    let text = text.replacen("[value]\n", "[value]\nmax_grad_norm = 0.25\n", 1);
    std::fs::write(&changed, text).unwrap();
    let err = reproduce_fails(cwd, &["fig4", "--out", "st"], &configs);
    assert!(
        err.contains("sensor_emission_gail__preset__s100") && err.contains("another config"),
        "{err}"
    );

    // A run whose metrics.csv lost rows is not finished: its job names the damage.
    let m = cwd.join("st/runs/sensor_dephasing_qgail__preset__s100/metrics.csv");
    let text = std::fs::read_to_string(&m).unwrap();
    let kept: Vec<&str> = text.lines().take(2).collect();
    std::fs::write(&m, kept.join("\n") + "\n").unwrap();
    let err = reproduce_fails(cwd, &["fig4", "--out", "st"], &repo);
    assert!(
        err.contains("sensor_dephasing_qgail__preset__s100") && err.contains("damaged"),
        "{err}"
    );

    // Collecting from nothing, or from a file, is an error, not an empty figure.
    for bad in [
        "nowhere",
        "st/runs/sensor_dephasing_qgail__preset__s100/config.toml",
    ] {
        let err = reproduce_fails(cwd, &["fig4", "--out", "x", "--collect", bad], &repo);
        assert!(err.contains("--collect"), "{bad}: {err}");
    }

    reproduce(cwd, &["claims", "--out", "table", "--collect", "st"]);
    let md = std::fs::read_to_string(cwd.join("table/results.md")).unwrap();
    assert!(md.contains("QUICK RUN"), "{md}");
    assert!(!md.contains("NaN"), "{md}");
    let rows: Vec<&str> = md
        .lines()
        .filter(|l| l.starts_with("| C") || l.starts_with("| 5."))
        .collect();
    // Per sensor: QGAIL reaches GRAPE, GAIL beside it, above no control, 100 iterations,
    // faster than GAIL (the figure-5 controls are not in figure 4's plan).
    let sensor: Vec<&&str> = rows.iter().filter(|l| l.contains("fig 4(")).collect();
    assert_eq!(sensor.len(), 10, "{md}");
    for l in &sensor {
        assert!(l.contains("(n = 1") || l.contains("reached"), "{l}");
        assert!(!l.ends_with("| no data |"), "{l}");
    }
    // Table B1's specification rows are checks that need no runs.
    for l in rows
        .iter()
        .filter(|l| l.contains("CartPole-v1") && !l.contains("fig 5") && !l.contains("(B1"))
    {
        assert!(l.ends_with("| no data |"), "{l}");
    }
}

#[test]
fn figure_d4_trains_the_cqc_runs_and_results_md_gains_the_appendix_rows() {
    let dir = tempfile::tempdir().unwrap();
    let cwd = dir.path();
    let o = reproduce(cwd, &["figD4", "--out", "st", "--appendix-seeds", "100"]);
    assert!(stdout(&o).contains("3 jobs trained"), "{}", stdout(&o));
    let fig = std::fs::read(cwd.join("st/figures/figD4.png")).unwrap();
    assert_eq!(&fig[1..4], b"PNG");
    let cfg = std::fs::read_to_string(
        cwd.join("st/runs/sensor_dephasing_cqc__L10-trained__s100/config.toml"),
    )
    .unwrap();
    assert!(
        cfg.contains("kind = \"cqc\"") && cfg.contains("layers = 10"),
        "{cfg}"
    );

    reproduce(
        cwd,
        &[
            "claims",
            "--out",
            "table",
            "--collect",
            "st",
            "--appendix-seeds",
            "100",
        ],
    );
    let md = std::fs::read_to_string(cwd.join("table/results.md")).unwrap();
    let appendix = &md[md.find("## Appendix D").expect("an appendix section")..];
    let rows: Vec<&str> = appendix.lines().filter(|l| l.starts_with("| C1")).collect();
    // D1, D2–D3 (two tasks), D4 (four), D5 (two), and the dynamics of D2 (seven: C110,
    // C112–C117) and D5 (four: C130, C131, C134, C136).
    assert_eq!(rows.len(), 20, "{appendix}");
    let d4: Vec<&&str> = rows.iter().filter(|l| l.contains("fig D4")).collect();
    assert_eq!(d4.len(), 4, "{appendix}");
    // One seed: no interval, and never "reproduced" or "contradicted".
    for l in &d4 {
        assert!(
            !l.ends_with("| no data |") && l.contains("too few runs for an interval"),
            "{l}"
        );
        assert!(
            l.ends_with("| partly reproduced |") || l.ends_with("| not reproduced |"),
            "{l}"
        );
    }
    assert!(d4[0].contains("× GRAPE"), "{}", d4[0]);
    for l in rows.iter().filter(|l| !l.contains("fig D4")) {
        assert!(l.ends_with("| no data |"), "{l}");
    }
    assert!(!appendix.contains("NaN"), "{appendix}");
    assert!(appendix.contains("Missing appendix runs"), "{appendix}");
}

/// The pids of live `qgail` processes whose command line mentions `needle`.
#[cfg(target_os = "linux")]
fn processes_with(needle: &str) -> Vec<u32> {
    std::fs::read_dir("/proc")
        .unwrap()
        .flatten()
        .filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok())
        .filter(|pid| {
            let cmd = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
            let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
            // A zombie (state Z) has ended; only live processes count.
            let zombie = stat
                .rsplit(')')
                .next()
                .is_some_and(|r| r.trim_start().starts_with('Z'));
            !zombie && String::from_utf8_lossy(&cmd).contains(needle)
        })
        .collect()
}

#[cfg(target_os = "linux")]
#[test]
fn sigterm_to_reproduce_stops_its_children_and_the_study_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let cwd = dir.path();
    let out = cwd.join("sigstudy");
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    reproduce_common::record_toy_paper_experts(&cwd.join("experts"));
    let start = || {
        std::process::Command::new(env!("CARGO_BIN_EXE_qgail"))
            .current_dir(cwd)
            .args(["reproduce", "fig4", "--quick", "--iterations", "40"])
            .args(["--seeds", "100", "--jobs", "2", "--out"])
            .arg(&out)
            .arg("--configs")
            .arg(&configs)
            .env("RAYON_NUM_THREADS", "1")
            .env("QGAIL_EXPERTS", cwd.join("experts"))
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let parent = start();
    let needle = out.to_string_lossy().to_string();
    // Wait until two children train.
    let t0 = std::time::Instant::now();
    while processes_with(&needle).len() < 3 {
        assert!(t0.elapsed().as_secs() < 60, "no children started");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::process::Command::new("kill")
        .args(["-TERM", &parent.id().to_string()])
        .status()
        .unwrap();
    let o = parent.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(!o.status.success(), "{err}");
    assert!(err.contains("stopped by signal 15"), "{err}");
    std::thread::sleep(std::time::Duration::from_millis(200));
    assert_eq!(
        processes_with(&needle),
        Vec::<u32>::new(),
        "orphaned children"
    );
    // The same command finishes the study.
    let o = start().wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
