//! `qgail reproduce` end to end at a toy budget (two iterations, one seed): figure 4 trains its
//! six sensor runs (two presets per sensor and the warm-started dephasing presets' cells
//! without the warm start, which the convergence claim reads) and draws the figure, a second invocation reuses every run, `--collect`
//! from another folder draws the same figure, and `results.md` from those runs fills the
//! sensor rows with numbers and says "no data" (never a number or NaN) where runs are missing.
//! Runs in a temporary directory with its own expert cache (`QGAIL_EXPERTS`), where the GRAPE
//! experts are recorded.

use std::path::Path;
use std::process::Output;

fn reproduce(cwd: &Path, args: &[&str]) -> Output {
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_qgail"))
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
        .args(["--configs", configs.to_str().unwrap()])
        .env("RAYON_NUM_THREADS", "1")
        .env("QGAIL_EXPERTS", cwd.join("experts"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).to_string()
}

#[test]
fn figure_4_trains_reuses_collects_and_the_claims_table_never_invents_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let cwd = dir.path();
    let o = reproduce(cwd, &["fig4", "--out", "st"]);
    assert!(stdout(&o).contains("6 jobs trained"), "{}", stdout(&o));
    let runs: Vec<String> = std::fs::read_dir(cwd.join("st/runs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    assert_eq!(runs.len(), 6, "{runs:?}");
    assert!(
        runs.iter()
            .any(|r| r == "sensor_dephasing_qgail__T5-L1-fixed__s100")
            && runs
                .iter()
                .any(|r| r == "sensor_dephasing_gail__no-warm-start__s100"),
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
    assert!(stdout(&o).contains("6 reused"), "{}", stdout(&o));

    reproduce(cwd, &["fig4", "--out", "drawn", "--collect", "st"]);
    assert_eq!(
        std::fs::read(cwd.join("drawn/figures/fig4.png")).unwrap(),
        fig
    );

    reproduce(cwd, &["claims", "--out", "table", "--collect", "st"]);
    let md = std::fs::read_to_string(cwd.join("table/results.md")).unwrap();
    assert!(md.contains("QUICK RUN"), "{md}");
    assert!(!md.contains("NaN"), "{md}");
    let rows: Vec<&str> = md.lines().filter(|l| l.starts_with("| 5.")).collect();
    let sensor: Vec<&&str> = rows.iter().filter(|l| l.starts_with("| 5.3")).collect();
    assert_eq!(sensor.len(), 6, "{md}");
    for l in &sensor {
        assert!(l.contains("(n = 1)") || l.contains("reached"), "{l}");
        assert!(!l.ends_with("| no data |"), "{l}");
    }
    for l in rows
        .iter()
        .filter(|l| l.contains("CartPole-v1") && !l.contains("5.4"))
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
    let rows: Vec<&str> = appendix.lines().filter(|l| l.starts_with("| D")).collect();
    assert_eq!(rows.len(), 6, "{appendix}");
    let d4 = rows.iter().find(|l| l.contains("fig D4")).unwrap();
    assert!(
        !d4.ends_with("| no data |") && d4.contains("× GRAPE"),
        "{d4}"
    );
    for l in rows.iter().filter(|l| !l.contains("fig D4")) {
        assert!(l.ends_with("| no data |"), "{l}");
    }
    assert!(!appendix.contains("NaN"), "{appendix}");
    assert!(appendix.contains("Missing appendix runs"), "{appendix}");
}
