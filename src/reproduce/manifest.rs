//! A study's manifest (`<out>/manifest.json`): what the study was frozen on — every preset's
//! config hash, the commits of the `qgail` binaries that trained into the folder, and the
//! seeds. The first `qgail reproduce` that trains into a folder writes it; a later one whose
//! presets hash differently is refused before any job starts (a changed preset is a new
//! study on new seeds: docs/reproduce.md, "The protocol"). Quick studies are not results and
//! are not checked. `results.md` prints the manifest at its top.
//!
//! The experts target (`qgail reproduce experts`) keeps a manifest of its own,
//! `<out>/manifest_experts.json`, with each expert cell's command hash in place of the
//! presets': it trains no imitator, so the training study's manifest keeps only the commits
//! that trained into its runs.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use super::plan::{load_preset, Job, JobKind, Presets};
use qgail_core::failure::BadInput;
use qgail_core::gail::run_dir::config_hash;

/// The manifest's file name in a study folder.
pub const MANIFEST: &str = "manifest.json";

/// The experts target's manifest in a study folder.
pub const EXPERTS_MANIFEST: &str = "manifest_experts.json";

/// The commit this binary was built from (`unknown` outside a git checkout; `-dirty` with
/// uncommitted changes to tracked files).
pub const COMMIT: &str = env!("QGAIL_COMMIT");

/// What a study was frozen on.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Manifest {
    /// Preset name → its config hash (`run_dir::hash::config_hash`, the hash every run
    /// directory of it records).
    pub presets: BTreeMap<String, String>,
    /// The commits of the binaries that trained into the folder, in the order they first did.
    pub commits: Vec<String>,
    /// Every seed trained into the folder.
    pub seeds: BTreeSet<u64>,
}

impl Manifest {
    /// The manifest of the presets that `jobs` train (an expert job: its cell, with the
    /// hash of its command), at this binary's commit.
    pub fn of(jobs: &[Job], configs: &Presets) -> Result<Self> {
        let mut presets = BTreeMap::new();
        for j in jobs {
            if let JobKind::Expert(e) = &j.kind {
                let mut h = qgail_core::nn::checkpoint::digest::Fnv64::default();
                for part in [&e.env, &e.algo]
                    .into_iter()
                    .chain(&e.sets)
                    .chain(&e.env_set)
                {
                    h.field(part.as_bytes());
                }
                presets.insert(j.variant.name.clone(), h.tag());
            } else if !presets.contains_key(&j.variant.preset) {
                let cfg = load_preset(configs, &j.variant.preset)?;
                presets.insert(j.variant.preset.clone(), config_hash(&cfg)?);
            }
        }
        Ok(Self {
            presets,
            commits: vec![COMMIT.to_string()],
            seeds: jobs.iter().map(|j| j.seed).collect(),
        })
    }

    /// The manifest in the study folder `dir`, if there is a readable one.
    pub fn read(dir: &Path) -> Option<Self> {
        Self::read_from(dir, MANIFEST)
    }

    /// The manifest `name` ([`MANIFEST`] or [`EXPERTS_MANIFEST`]) in `dir`, if it reads.
    pub fn read_from(dir: &Path, name: &str) -> Option<Self> {
        let text = std::fs::read_to_string(dir.join(name)).ok()?;
        serde_json::from_str(&text).ok()
    }

    /// `self` merged into the manifest `old` of the same folder: refused when a preset both
    /// name hashes differently; otherwise the union of presets, commits and seeds.
    pub fn merged_into(&self, old: &Self, dir: &Path) -> Result<Self> {
        let changed: Vec<String> = self
            .presets
            .iter()
            .filter_map(|(p, h)| {
                let was = old.presets.get(p)?;
                (was != h).then(|| format!("{p} (frozen {was}, now {h})"))
            })
            .collect();
        if !changed.is_empty() {
            bail!(BadInput(format!(
                "the study {} was frozen on other presets: {}; a changed preset is a new study — train it into a new --out on new seeds, and keep this one (docs/reproduce.md, \"The protocol\")",
                dir.display(),
                changed.join(", ")
            )));
        }
        let mut m = old.clone();
        m.presets.extend(self.presets.clone());
        for c in &self.commits {
            if !m.commits.contains(c) {
                m.commits.push(c.clone());
            }
        }
        m.seeds.extend(self.seeds.iter().copied());
        Ok(m)
    }

    /// Record `self` in the study folder `dir`, or check it against the manifest there and
    /// record the union (see [`Manifest::merged_into`]).
    pub fn record(&self, dir: &Path) -> Result<()> {
        self.record_as(dir, MANIFEST)
    }

    /// [`Manifest::record`] into the manifest file `name` of `dir`.
    pub fn record_as(&self, dir: &Path, name: &str) -> Result<()> {
        let path = dir.join(name);
        let m = match std::fs::read_to_string(&path) {
            Ok(text) => {
                let old: Self = serde_json::from_str(&text).map_err(|e| {
                    BadInput(format!(
                        "{}: not a study manifest ({e}); move it away to start the study afresh",
                        path.display()
                    ))
                })?;
                self.merged_into(&old, dir)?
            }
            Err(_) => self.clone(),
        };
        let mut text = serde_json::to_string_pretty(&m)?;
        text.push('\n');
        qgail_core::nn::checkpoint::write_atomic(&path, text.as_bytes())
            .with_context(|| format!("writing {}", path.display()))
    }

    /// The lines `results.md` prints at its top.
    pub fn markdown(&self) -> String {
        self.markdown_of("Frozen on", "presets (config hashes)")
    }

    /// The manifest's line: `what` commit(s) …; `of` (the keys' name): ….
    pub fn markdown_of(&self, what: &str, of: &str) -> String {
        let presets: Vec<String> = self
            .presets
            .iter()
            .map(|(p, h)| format!("`{p}` {h}"))
            .collect();
        format!(
            "**{what}** commit{} {}; {of}: {}.\n",
            if self.commits.len() == 1 { "" } else { "s" },
            self.commits
                .iter()
                .map(|c| format!("`{c}`"))
                .collect::<Vec<_>>()
                .join(", "),
            presets.join(", ")
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(preset_hash: &str, commit: &str, seed: u64) -> Manifest {
        Manifest {
            presets: BTreeMap::from([("cartpole_qgail".to_string(), preset_hash.to_string())]),
            commits: vec![commit.into()],
            seeds: BTreeSet::from([seed]),
        }
    }

    #[test]
    fn a_changed_preset_is_refused_and_the_rest_merges() {
        let dir = tempfile::tempdir().unwrap();
        m("fnv1a64:aa", "c1", 1000).record(dir.path()).unwrap();
        // Same presets, another commit and seed: recorded beside the first.
        m("fnv1a64:aa", "c2", 1001).record(dir.path()).unwrap();
        let got = Manifest::read(dir.path()).unwrap();
        assert_eq!(got.commits, ["c1", "c2"]);
        assert_eq!(got.seeds, BTreeSet::from([1000, 1001]));
        assert!(got.markdown().contains("commits `c1`, `c2`"));
        // Another hash of the same preset: refused, naming it, and the file is unchanged.
        let err = m("fnv1a64:bb", "c3", 1000)
            .record(dir.path())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("cartpole_qgail (frozen fnv1a64:aa, now fnv1a64:bb)"),
            "{err}"
        );
        assert_eq!(Manifest::read(dir.path()).unwrap(), got);
        // A damaged manifest is named.
        std::fs::write(dir.path().join(MANIFEST), "{").unwrap();
        let err = m("fnv1a64:aa", "c1", 1000)
            .record(dir.path())
            .unwrap_err()
            .to_string();
        assert!(err.contains("not a study manifest"), "{err}");
    }

    #[test]
    fn the_plan_s_presets_are_hashed() {
        let opts = super::super::plan::PlanOptions {
            configs: Presets::BuiltIn,
            seeds: vec![1000],
            appendix_seeds: vec![1000],
            quick: false,
            iterations: None,
        };
        let jobs = super::super::plan::jobs(&[super::super::plan::Figure::Fig4], &opts).unwrap();
        let man = Manifest::of(&jobs, &Presets::BuiltIn).unwrap();
        assert_eq!(man.presets.len(), 4);
        assert!(man.presets.values().all(|h| h.starts_with("fnv1a64:")));
        assert_eq!(man.seeds, BTreeSet::from([1000]));
    }

    #[test]
    fn expert_cells_are_hashed_by_their_command_in_their_own_manifest() {
        let dir = tempfile::tempdir().unwrap();
        let jobs = super::super::experts::jobs(&[1000], false);
        let man = Manifest::of(&jobs, &Presets::BuiltIn).unwrap();
        assert_eq!(man.presets.len(), super::super::experts::CELLS.len());
        let a = &man.presets["dephasing-a3c-paper"];
        let b = &man.presets["dephasing-a3c-paper-scale1"];
        assert!(a.starts_with("fnv1a64:") && a != b, "{a} {b}");
        man.record_as(dir.path(), EXPERTS_MANIFEST).unwrap();
        assert!(Manifest::read(dir.path()).is_none());
        let back = Manifest::read_from(dir.path(), EXPERTS_MANIFEST).unwrap();
        assert_eq!(back, man);
        let line = back.markdown_of("Experts trained on", "cells (command hashes)");
        assert!(
            line.starts_with("**Experts trained on** commit `"),
            "{line}"
        );
    }
}
