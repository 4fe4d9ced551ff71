//! Embeds the commit the binary is built from (`QGAIL_COMMIT`), so that a study records the
//! code it was trained with: `git rev-parse HEAD`, with `-dirty` when tracked files differ
//! from it, or `unknown` outside a git checkout (a source archive).

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let o = Command::new("git").args(args).output().ok()?;
    o.status
        .success()
        .then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

fn main() {
    let commit = match git(&["rev-parse", "HEAD"]) {
        Some(c) if !c.is_empty() => {
            let dirty = git(&["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty());
            if dirty {
                format!("{c}-dirty")
            } else {
                c
            }
        }
        _ => "unknown".to_string(),
    };
    println!("cargo:rustc-env=QGAIL_COMMIT={commit}");
    // Rerun on a new commit (HEAD, the index, the branch refs) and on an edit of the
    // sources (the dirty flag).
    for path in [
        ".git/HEAD",
        ".git/index",
        ".git/refs/heads",
        "src",
        "crates/qgail-core/src",
        "configs",
        "Cargo.toml",
        "Cargo.lock",
    ] {
        println!("cargo:rerun-if-changed={path}");
    }
}
