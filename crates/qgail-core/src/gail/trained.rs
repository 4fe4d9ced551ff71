//! The two ends of a run that every front end shares (the CLI, the Python package, the
//! noise studies): getting a config's expert pairs ready before a run, and reopening a
//! finished (or interrupted) run with its trained policy.

use std::path::Path;

use anyhow::{bail, Context, Result};
use candle_core::Device;

use super::algorithm::streams;
use super::build::build_policy;
use super::config::GailConfig;
use super::expert::{ensure_expert, expert_path, file_checksum, load_expert, ExpertData};
use super::run::selected_policy;
use super::run_dir::{CheckpointMeta, RunDir};
use super::select::SelectedMeta;
use super::state::load_policy;
use crate::policy::Policy;
use crate::rl::experts::Progress;

/// The config's expert demonstrations as pairs, recorded first if the file is missing
/// (`progress` sees that recording); the experts cache is [`super::expert::experts_dir`]`(None)`.
/// Leaves `cfg` as it is: [`pin_expert`] also records the file and checksum in it.
pub fn prepare_expert(cfg: &GailConfig, progress: Progress<'_>) -> Result<ExpertData> {
    pin_expert(&mut cfg.clone(), None, progress).map(|(data, _)| data)
}

/// The config's expert demonstrations as pairs, from the file [`expert_path`] resolves
/// (with `experts_dir` as the cache; `None`: the default), recorded first if missing.
/// `cfg` then names that file by its absolute path and holds its checksum, so the run's
/// `config.toml` records both. A config that already holds a checksum (a resumed run's)
/// refuses a missing or changed file. Returns the pairs and whether the file was recorded.
pub fn pin_expert(
    cfg: &mut GailConfig,
    experts_dir: Option<&Path>,
    progress: Progress<'_>,
) -> Result<(ExpertData, bool)> {
    let path = expert_path(cfg, experts_dir)?;
    let pinned = !cfg.expert_checksum.is_empty();
    if pinned && !path.is_file() {
        bail!(
            "expert file {} is missing, but this config pins it (expert_checksum = {}); restore the file, or start a new run",
            path.display(),
            cfg.expert_checksum
        );
    }
    let recorded = ensure_expert(cfg, &path, progress)?;
    let checksum = file_checksum(&path)?;
    if pinned && checksum != cfg.expert_checksum {
        bail!(
            "expert file {} changed since this config pinned it (checksum {checksum}, expected {}); restore the file, or start a new run",
            path.display(),
            cfg.expert_checksum
        );
    }
    let task = crate::tasks::task(&cfg.env)?;
    let data = load_expert(
        &path,
        &cfg.env,
        task.observation_space().dim(),
        &task.action_space(),
        cfg.expert_episodes,
        cfg.disc.absorbing,
    )?;
    cfg.expert = path.to_string_lossy().into_owned();
    cfg.expert_checksum = checksum;
    Ok((data, recorded))
}

/// A run directory reopened with its config and the policy it reports.
pub struct TrainedRun {
    pub dir: RunDir,
    pub cfg: GailConfig,
    pub policy: Box<dyn Policy>,
    /// The checkpoint's training progress (iteration, steps, time to target…).
    pub meta: CheckpointMeta,
    /// `Some` when `policy` is the run's selected one (`select` other than `last`), not the
    /// last checkpoint's.
    pub selected: Option<SelectedMeta>,
}

impl TrainedRun {
    /// Open `path` and rebuild the policy the run reports: `selected.safetensors` when the
    /// run selects one ([`crate::gail::select`]), else the last `checkpoint.safetensors`. A
    /// finished run whose summary reports the selected policy but whose file is gone is an
    /// error, never silently the last checkpoint (an unfinished run that has selected
    /// nothing yet reports its last checkpoint).
    pub fn open(path: &Path) -> Result<Self> {
        let mut run = Self::open_last(path)?;
        let reports_selected = run
            .dir
            .read_summary()
            .is_ok_and(|s| s.checkpoint == "selected");
        if reports_selected && !run.dir.has_selected() {
            bail!(
                "{}: summary.json reports the selected policy, but {} is missing; restore it (the last checkpoint is not the policy this run reports)",
                path.display(),
                run.dir.file(super::select::SELECTED).display()
            );
        }
        if run.cfg.select.selects() && run.dir.has_selected() {
            let (_, sel) = run.dir.load_selected()?;
            run.policy = selected_policy(&run.cfg, &run.dir)?;
            run.selected = Some(sel);
        }
        Ok(run)
    }

    /// Which of the run's policies `policy` is, for a header or a log line: the selected
    /// one and its iteration, or the last checkpoint's.
    pub fn policy_description(&self) -> String {
        match &self.selected {
            Some(s) => format!(
                "selected policy of iteration {}, {} iterations trained",
                s.iteration, self.meta.iteration
            ),
            None => format!("last checkpoint, at iteration {}", self.meta.iteration),
        }
    }

    /// Open `path` with the policy of its last checkpoint, whatever the run selects.
    pub fn open_last(path: &Path) -> Result<Self> {
        let dir = RunDir::open(path)?;
        let cfg = dir.read_config()?;
        let (ckpt, meta) = dir.load_checkpoint()?;
        let task = crate::tasks::task(&cfg.env)?;
        let mut rng = crate::rng::stream(cfg.seed, streams::POLICY_INIT);
        let policy = build_policy(
            &cfg,
            task.observation_space().dim(),
            &task.action_space(),
            &mut rng,
            &Device::Cpu,
        )?;
        load_policy(policy.as_ref(), &|k| ckpt.get(k).cloned()).with_context(|| {
            format!("{}: loading the policy from the checkpoint", path.display())
        })?;
        Ok(Self {
            dir,
            cfg,
            policy,
            meta,
            selected: None,
        })
    }
}

/// The seed of a run's final evaluation (evaluating with it repeats `summary.json`'s).
pub fn final_eval_seed(cfg: &GailConfig) -> u64 {
    rand::Rng::random(&mut crate::rng::stream(cfg.seed, streams::FINAL_EVAL))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::demos::{DemoActions, Demonstrations};

    /// Two CartPole episodes of 10 and 12 steps (the values only need to be plausible).
    fn write_demos(path: &Path, first_action: i64) {
        let n = 22;
        let mut actions = vec![0; n];
        actions[0] = first_action;
        Demonstrations {
            env_id: "CartPole-v1".into(),
            algo: "test".into(),
            seed: None,
            obs_dim: 4,
            observations: (0..n * 4).map(|i| (i as f64 * 0.37).sin() * 0.05).collect(),
            actions: DemoActions::Discrete(actions),
            rewards: vec![1.0; n],
            episode_lengths: vec![10, 12],
            episode_returns: vec![10.0, 12.0],
            qfi: None,
            terminated: None,
            truncated: None,
        }
        .save(path)
        .unwrap();
    }

    #[test]
    fn pinning_records_path_and_checksum_and_refuses_a_changed_or_missing_file() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("e.npz");
        write_demos(&file, 0);
        let mut cfg = GailConfig {
            expert: file.to_string_lossy().into_owned(),
            expert_episodes: 0,
            ..GailConfig::default()
        };
        let (data, recorded) = pin_expert(&mut cfg, None, &mut |_, _, _| {}).unwrap();
        assert!(!recorded);
        assert_eq!((data.episodes, data.pairs.len()), (2, 22));
        assert_eq!(cfg.expert_checksum, file_checksum(&file).unwrap());
        assert!(cfg.expert_checksum.starts_with("fnv1a64:"));
        // The same file again is accepted by the pinned config.
        let again = pin_expert(&mut cfg.clone(), None, &mut |_, _, _| {});
        assert!(again.is_ok());
        write_demos(&file, 1);
        let e = pin_expert(&mut cfg.clone(), None, &mut |_, _, _| {}).unwrap_err();
        assert!(
            e.to_string()
                .contains("changed since this config pinned it"),
            "{e}"
        );
        std::fs::remove_file(&file).unwrap();
        let e = pin_expert(&mut cfg.clone(), None, &mut |_, _, _| {}).unwrap_err();
        assert!(e.to_string().contains("is missing"), "{e}");
    }
}
