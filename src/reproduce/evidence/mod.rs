//! The evidence of a study: one archive ([`archive`]) that holds everything its figures and
//! `results.md` are drawn from and that the repository alone cannot recompute, so that they
//! can be redrawn anywhere, byte for byte, by `qgail reproduce FIG --from-evidence FILE`.
//!
//! Its entries, in sorted order:
//! - `runs/<job id>/config.toml`, `metrics.csv`, `summary.json` of every job of the plan
//!   that has a run (never a checkpoint, a log or a figure);
//! - `grape_<name>.json`, the study folder's GRAPE caches (recomputable, but slow: the
//!   optimum of each sensor task and the reference computations of `results.md`), and its
//!   `manifest.json` (what the study was frozen on, [`super::manifest`]);
//! - `references.json` ([`Recorded`]): the experts' levels, each sensor run's replayed
//!   episode and each run's gradient-step maxima, which drawing would otherwise read from
//!   the experts cache, the checkpoints and `grad_steps.csv`.

pub mod archive;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::collect::{find_run, Results};
use super::plan::{Job, Presets};
use super::sidecar::Recorded;
use archive::ArchiveError;
use qgail_core::gail::run_dir::{CONFIG, METRICS, SUMMARY};

/// The entry holding the [`Recorded`] values.
pub const REFERENCES: &str = "references.json";
/// The files of a run the evidence carries.
pub const RUN_FILES: [&str; 3] = [CONFIG, METRICS, SUMMARY];

/// Whether `name` is a file of the study folder the evidence carries: a GRAPE cache or the
/// study's manifest.
fn is_study_file(name: &str) -> bool {
    is_grape(name) || name == super::manifest::MANIFEST
}

/// Whether `name` is a GRAPE cache's file name, `grape_<name>.json`.
fn is_grape(name: &str) -> bool {
    name.strip_prefix("grape_")
        .and_then(|n| n.strip_suffix(".json"))
        .is_some_and(|env| !env.is_empty() && !env.contains('/'))
}

/// What [`files`] gathered, beside the files.
#[derive(Clone, Debug, Default)]
pub struct Gathered {
    /// Name → contents of every entry.
    pub files: BTreeMap<String, Vec<u8>>,
    /// Runs carried.
    pub runs: usize,
    /// Sensor runs whose policy could not be replayed (id, why): figure 4 cannot show their
    /// controls from the evidence.
    pub unreplayed: Vec<(String, String)>,
}

/// The evidence's entries for `jobs` (deduplicated by id), whose runs lie under `roots`
/// and are read as `res`; `out` is the study folder whose GRAPE caches are carried, and
/// the expert levels of the presets of `presets_of` are recorded.
pub fn files(
    jobs: &[Job],
    roots: &[PathBuf],
    res: &Results,
    out: &Path,
    presets_of: &[Job],
    configs: &Presets,
) -> Result<Gathered> {
    let mut g = Gathered::default();
    for job in jobs {
        let Some(dir) = find_run(&job.id, roots) else {
            continue;
        };
        let name = |f: &str| format!("runs/{}/{f}", job.id);
        if g.files.contains_key(&name(SUMMARY)) {
            continue;
        }
        g.runs += 1;
        for f in RUN_FILES {
            let p = dir.join(f);
            if p.is_file() {
                let bytes =
                    std::fs::read(&p).with_context(|| format!("cannot read {}", p.display()))?;
                g.files.insert(name(f), bytes);
            }
        }
    }
    if let Ok(entries) = std::fs::read_dir(out) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if is_study_file(&name) && e.path().is_file() {
                let bytes = std::fs::read(e.path())
                    .with_context(|| format!("cannot read {}", e.path().display()))?;
                g.files.insert(name, bytes);
            }
        }
    }
    let (rec, unreplayed) = Recorded::record(res, presets_of, configs)?;
    g.unreplayed = unreplayed;
    g.files
        .insert(REFERENCES.into(), serde_json::to_vec_pretty(&rec)?);
    Ok(g)
}

/// Write `files` as the evidence archive `file` (replacing it whole).
pub fn write(file: &Path, files: &BTreeMap<String, Vec<u8>>) -> Result<()> {
    let bytes = archive::write(file, files)?;
    qgail_core::output::write_file(file, &bytes)
}

/// An evidence archive, read and checked.
#[derive(Clone, Debug)]
pub struct Evidence {
    pub file: PathBuf,
    pub files: BTreeMap<String, Vec<u8>>,
    pub recorded: Recorded,
}

impl Evidence {
    /// Read `file`, refusing (naming the file and the entry) an archive that is damaged,
    /// holds anything but evidence files, or whose `references.json` is missing or unreadable.
    pub fn open(file: &Path) -> Result<Self, ArchiveError> {
        let err = |entry: Option<&str>, why: String| ArchiveError {
            file: file.to_path_buf(),
            entry: entry.map(str::to_string),
            why,
        };
        let bytes = std::fs::read(file).map_err(|e| err(None, format!("cannot read it: {e}")))?;
        Self::from_bytes(file, &bytes)
    }

    /// [`Evidence::open`] on the archive's bytes; `file` names it in errors.
    pub fn from_bytes(file: &Path, bytes: &[u8]) -> Result<Self, ArchiveError> {
        let err = |entry: Option<&str>, why: String| ArchiveError {
            file: file.to_path_buf(),
            entry: entry.map(str::to_string),
            why,
        };
        let files = archive::read(file, bytes)?;
        for name in files.keys() {
            let run_file = name
                .strip_prefix("runs/")
                .and_then(|r| r.split_once('/'))
                .is_some_and(|(id, f)| !id.is_empty() && RUN_FILES.contains(&f));
            if !(run_file || is_study_file(name) || name == REFERENCES) {
                return Err(err(
                    Some(name),
                    "not an evidence file (runs/<id>/{config.toml,metrics.csv,summary.json}, grape_<env>.json, manifest.json, references.json)".into(),
                ));
            }
        }
        let refs = files.get(REFERENCES).ok_or_else(|| {
            err(
                Some(REFERENCES),
                "missing: not an archive `reproduce --evidence` wrote".into(),
            )
        })?;
        let recorded = serde_json::from_slice(refs)
            .map_err(|e| err(Some(REFERENCES), format!("unreadable: {e}")))?;
        Ok(Self {
            file: file.to_path_buf(),
            files,
            recorded,
        })
    }

    /// Unpack the runs into `root/runs/<id>/` (a folder to `--collect` from) and the GRAPE
    /// caches into the study folder `out`, where drawing looks for them.
    pub fn unpack(&self, root: &Path, out: &Path) -> Result<()> {
        for (name, bytes) in &self.files {
            let path = if name.starts_with("runs/") {
                root.join(name)
            } else if is_study_file(name) {
                out.join(name)
            } else {
                continue;
            };
            qgail_core::output::write_file(&path, bytes)?;
        }
        Ok(())
    }

    /// The job ids with runs in the evidence.
    pub fn run_ids(&self) -> Vec<&str> {
        self.files
            .keys()
            .filter_map(|n| {
                n.strip_prefix("runs/")?
                    .strip_suffix(&format!("/{SUMMARY}"))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn archive_of(extra: &[(&str, &[u8])]) -> Vec<u8> {
        let mut files = BTreeMap::from([
            (
                "runs/a__preset__s100/config.toml".to_string(),
                b"env = 'x'".to_vec(),
            ),
            (
                "runs/a__preset__s100/summary.json".to_string(),
                b"{}".to_vec(),
            ),
            ("grape_sensor-dephasing.json".to_string(), b"{}".to_vec()),
        ]);
        for (n, b) in extra {
            files.insert(n.to_string(), b.to_vec());
        }
        archive::write(Path::new("e.zip"), &files).unwrap()
    }

    #[test]
    fn evidence_round_trips_and_unpacks_runs_and_grape_apart() {
        let rec = Recorded {
            experts: BTreeMap::from([("CartPole-v1_ppo_s0.npz".to_string(), 500.0)]),
            ..Default::default()
        };
        let json = serde_json::to_vec(&rec).unwrap();
        let a = archive_of(&[(REFERENCES, &json)]);
        let e = Evidence::from_bytes(Path::new("e.zip"), &a).unwrap();
        assert_eq!(e.recorded, rec);
        assert_eq!(e.run_ids(), vec!["a__preset__s100"]);
        let dir = tempfile::tempdir().unwrap();
        let (root, out) = (dir.path().join("root"), dir.path().join("out"));
        e.unpack(&root, &out).unwrap();
        assert!(root.join("runs/a__preset__s100/config.toml").is_file());
        assert!(out.join("grape_sensor-dephasing.json").is_file());
        assert!(!root.join(REFERENCES).exists());
    }

    #[test]
    fn foreign_or_missing_entries_are_refused_by_name() {
        let p = Path::new("e.zip");
        let e = Evidence::from_bytes(p, &archive_of(&[]))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("e.zip") && e.contains("`references.json`: missing"),
            "{e}"
        );
        let e = Evidence::from_bytes(p, &archive_of(&[(REFERENCES, b"{not json")]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("`references.json`: unreadable"), "{e}");
        let bad = archive_of(&[
            (REFERENCES, b"{}"),
            ("runs/a__preset__s100/model.safetensors", b""),
        ]);
        let e = Evidence::from_bytes(p, &bad).unwrap_err().to_string();
        assert!(
            e.contains("`runs/a__preset__s100/model.safetensors`: not an evidence file"),
            "{e}"
        );
        let e = Evidence::open(Path::new("/nonexistent/e.zip"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/e.zip: cannot read it"), "{e}");
    }
}
