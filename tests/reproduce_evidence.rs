//! The evidence of a study at a toy budget (two iterations, one seed): figure 4's eight sensor
//! runs are trained (with toy A3C+PPO experts, [`reproduce_common`]), the study is drawn (`all`: figures 3–5 and results.md, and `appendix`)
//! and its evidence exported twice to the same bytes; drawn again from the evidence alone —
//! in a fresh directory, with an empty experts cache and no runs — every figure and
//! results.md are byte-identical to the study's own. A missing or damaged archive is refused
//! in one line naming it.

use std::path::Path;
use std::process::Output;

mod reproduce_common;

/// `qgail reproduce ARGS --quick --iterations 2 --seeds 100 --appendix-seeds 100 --jobs 2
/// --configs <repo>/configs` in `cwd`, with the experts cache `experts`.
fn reproduce_with(cwd: &Path, experts: &Path, args: &[&str]) -> Output {
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    std::process::Command::new(env!("CARGO_BIN_EXE_qgail"))
        .current_dir(cwd)
        .arg("reproduce")
        .args(args)
        .args(["--quick", "--iterations", "2", "--seeds", "100"])
        .args(["--appendix-seeds", "100", "--jobs", "2", "--configs"])
        .arg(&configs)
        .env("RAYON_NUM_THREADS", "1")
        .env("QGAIL_EXPERTS", experts)
        .output()
        .unwrap()
}

fn ok(o: Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    String::from_utf8_lossy(&o.stdout).to_string()
}

fn fails(o: Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(!o.status.success(), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

/// Every file of `a/figures` and `a/results.md`, each equal to `b`'s; their names.
fn assert_same_drawing(a: &Path, b: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(a.join("figures"))
        .unwrap()
        .map(|e| format!("figures/{}", e.unwrap().file_name().to_string_lossy()))
        .collect();
    names.sort();
    names.push("results.md".into());
    for n in &names {
        let (x, y) = (std::fs::read(a.join(n)), std::fs::read(b.join(n)));
        let x = x.unwrap_or_else(|e| panic!("{}: {e}", a.join(n).display()));
        let y = y.unwrap_or_else(|e| panic!("{}: {e}", b.join(n).display()));
        assert!(
            x == y,
            "{n} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
    let drawn = std::fs::read_dir(b.join("figures")).unwrap().count();
    assert_eq!(drawn + 1, names.len(), "{} drew other figures", b.display());
    names
}

#[test]
fn the_evidence_alone_redraws_the_study_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let cwd = dir.path();
    let experts = cwd.join("experts");
    reproduce_common::record_toy_paper_experts(&experts);
    let out = ok(reproduce_with(cwd, &experts, &["fig4", "--out", "st"]));
    assert!(out.contains("8 jobs trained"), "{out}");
    let fig4 = std::fs::read(cwd.join("st/figures/fig4.png")).unwrap();

    // The study drawn from its folder, and its evidence exported twice.
    let out = ok(reproduce_with(
        cwd,
        &experts,
        &[
            "all",
            "--collect",
            "st",
            "--out",
            "st",
            "--evidence",
            "ev.zip",
        ],
    ));
    assert!(out.contains("evidence: 8 runs in ev.zip"), "{out}");
    assert_eq!(
        std::fs::read(cwd.join("st/figures/fig4.png")).unwrap(),
        fig4
    );
    ok(reproduce_with(
        cwd,
        &experts,
        &["appendix", "--collect", "st", "--out", "app"],
    ));
    std::thread::sleep(std::time::Duration::from_millis(1100));
    ok(reproduce_with(
        cwd,
        &experts,
        &[
            "all",
            "--collect",
            "st",
            "--out",
            "st",
            "--evidence",
            "again.zip",
        ],
    ));
    let ev = std::fs::read(cwd.join("ev.zip")).unwrap();
    assert!(
        ev == std::fs::read(cwd.join("again.zip")).unwrap(),
        "the archives differ"
    );

    // Only the runs' three files, the GRAPE caches and references.json.
    let zip = zip::ZipArchive::new(std::io::Cursor::new(&ev[..])).unwrap();
    let names: Vec<&str> = zip.file_names().collect();
    assert_eq!(
        names.iter().filter(|n| n.starts_with("runs/")).count(),
        24,
        "{names:?}"
    );
    for n in &names {
        assert!(
            n.ends_with("/config.toml")
                || n.ends_with("/metrics.csv")
                || n.ends_with("/summary.json")
                || (n.starts_with("grape_") && n.ends_with(".json"))
                || *n == "references.json",
            "{n}"
        );
    }
    assert!(names.contains(&"runs/sensor_dephasing_qgail__preset__s100/metrics.csv"));

    // Redrawn elsewhere from the evidence alone.
    let fresh = cwd.join("fresh");
    std::fs::create_dir(&fresh).unwrap();
    let empty = fresh.join("no-experts");
    let ev_path = cwd.join("ev.zip");
    let ev_arg = ev_path.to_str().unwrap();
    ok(reproduce_with(
        &fresh,
        &empty,
        &["all", "--from-evidence", ev_arg, "--out", "drawn"],
    ));
    let same = assert_same_drawing(&cwd.join("st"), &fresh.join("drawn"));
    for f in ["figures/fig3.png", "figures/fig4.png", "figures/fig5.png"] {
        assert!(same.iter().any(|n| n == f), "{same:?}");
    }
    ok(reproduce_with(
        &fresh,
        &empty,
        &["appendix", "--from-evidence", ev_arg, "--out", "drawn-app"],
    ));
    let same = assert_same_drawing(&cwd.join("app"), &fresh.join("drawn-app"));
    assert_eq!(same.len(), 6, "{same:?}");
    assert!(!empty.exists() || std::fs::read_dir(&empty).unwrap().count() == 0);
    let md = std::fs::read_to_string(fresh.join("drawn/results.md")).unwrap();
    assert!(
        md.contains("Command: `qgail reproduce all --quick --seeds 100 --iterations 2 --configs "),
        "{md}"
    );

    // A missing or damaged archive: one line naming it (and the entry), never a panic.
    let err = fails(reproduce_with(
        &fresh,
        &empty,
        &["fig4", "--from-evidence", "nowhere.zip", "--out", "x"],
    ));
    assert!(
        err.contains("evidence nowhere.zip: cannot read it"),
        "{err}"
    );
    std::fs::write(fresh.join("half.zip"), &ev[..ev.len() / 2]).unwrap();
    let err = fails(reproduce_with(
        &fresh,
        &empty,
        &["fig4", "--from-evidence", "half.zip", "--out", "x"],
    ));
    assert!(
        err.contains("evidence half.zip: not a zip archive"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}
