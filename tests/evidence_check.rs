//! The committed study's evidence against the committed drawing (`scripts/check-evidence.sh`
//! runs this; it is `#[ignore]`d so that `cargo test` does not draw the study twice):
//! `docs/results/evidence.zip` (or `$CHECK_EVIDENCE_RESULTS/evidence.zip`) is drawn again
//! from the archive alone — an empty experts cache, no runs — with the flags of the
//! `Command:` line of the committed `results.md`, `all`'s target and `appendix`, into a
//! temporary folder, and `results.md` and every figure must equal the committed files byte
//! for byte. Without an evidence file it says so in one line and passes.

use std::path::{Path, PathBuf};

/// The folder of the committed drawing: results.md, the figures and evidence.zip.
fn results_dir() -> PathBuf {
    std::env::var_os("CHECK_EVIDENCE_RESULTS").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/results"),
        PathBuf::from,
    )
}

/// `qgail reproduce TARGET FLAGS --from-evidence EVIDENCE --out OUT`; panics with its stderr.
fn draw(target: &str, flags: &[&str], evidence: &Path, out: &Path, experts: &Path) {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_qgail"))
        .arg("reproduce")
        .arg(target)
        .args(flags)
        .arg("--from-evidence")
        .arg(evidence)
        .arg("--out")
        .arg(out)
        .env("QGAIL_EXPERTS", experts)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "check-evidence: drawing {target} from {} failed: {}",
        evidence.display(),
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
#[ignore = "scripts/check-evidence.sh runs it"]
fn the_committed_evidence_redraws_the_committed_figures_and_results_md() {
    let results = results_dir();
    let evidence = results.join("evidence.zip");
    if !evidence.is_file() {
        println!(
            "check-evidence: no {} (the sealed study has not been exported yet); nothing to check",
            evidence.display()
        );
        return;
    }
    let md = std::fs::read_to_string(results.join("results.md")).unwrap();
    let command = md
        .lines()
        .find_map(|l| {
            l.strip_prefix("Command: `qgail reproduce ")?
                .split('`')
                .next()
        })
        .unwrap_or_else(|| {
            panic!(
                "check-evidence: {}/results.md has no `Command: `qgail reproduce …`` line",
                results.display()
            )
        });
    let mut words = command.split_whitespace();
    let target = words.next().expect("a target on the Command: line");
    let flags: Vec<&str> = words.collect();
    let tmp = tempfile::tempdir().unwrap();
    let experts = tmp.path().join("experts");
    let mut differ = Vec::new();
    for (t, compare_md) in [(target, true), ("appendix", false)] {
        let out = tmp.path().join(t);
        draw(t, &flags, &evidence, &out, &experts);
        let mut drawn: Vec<PathBuf> = std::fs::read_dir(out.join("figures"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        drawn.sort();
        if compare_md {
            drawn.push(out.join("results.md"));
        }
        for d in drawn {
            let committed = results.join(d.file_name().unwrap());
            if std::fs::read(&committed).ok() != std::fs::read(&d).ok() {
                differ.push(committed.display().to_string());
            }
        }
    }
    for f in &differ {
        eprintln!("check-evidence: {f} differs from its redraw from the evidence");
    }
    assert!(differ.is_empty(), "{} files differ", differ.len());
    println!(
        "check-evidence: {} redraws {}/results.md and every figure byte for byte",
        evidence.display(),
        results.display()
    );
}
