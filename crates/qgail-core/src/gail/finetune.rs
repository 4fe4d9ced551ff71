//! Fine-tuning a trained run on a noisy device (paper appendix E: train on a classical
//! computer, then fine-tune on the device): the run's reported policy (`last` or
//! `selected`), its value network and its discriminator (weights and input normalisation,
//! from its last checkpoint) start a new run of a few iterations under a noise model, with fresh optimizers and the
//! parent's config otherwise (no warm start: `bc.epochs = 0`). The new run directory
//! records its parent (`parent.json` and `summary.json`'s `parent`: path, config hash,
//! iteration, checkpoint), resumes like any run (`qgail train --resume DIR`) and counts
//! its circuit executions and shots ([`crate::noise::ledger`]).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use super::config::{GailConfig, NoiseMethod, PolicyKind};
use super::launch::{Event, Launch};
use super::run_dir::{config_hash, Parent, RunDir, Summary};
use super::stop::StopFlag;
use super::trained::pin_expert;
use crate::failure::BadInput;

/// What to fine-tune, and on which device.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FinetuneRequest {
    /// The trained run (a directory with `summary.json`).
    pub parent: PathBuf,
    /// The noise model, in the `--noise` grammar (`docs/noise.md`); not `none`.
    pub noise: String,
    /// The gradient: `density-matrix` (exact) or `parameter-shift` (needed for shots).
    pub noise_method: NoiseMethod,
    /// Shots per measurement basis and circuit execution (0: exact expectations).
    pub shots: u64,
    /// Trajectories per execution with `parameter-shift` (0: the density matrix).
    pub trajectories: u64,
    /// Iterations of Algorithm 1 under noise.
    pub iterations: usize,
    /// The new run directory (it must not hold a run); `None`: a new directory beside the
    /// parent, `<env>__qgail-finetune__<seed>__<time>`.
    pub out: Option<PathBuf>,
    /// The experts cache (as for [`super::launch::RunRequest`]).
    pub experts_dir: Option<PathBuf>,
    /// `key=value` overrides of the fine-tuned run's config, applied after the device and
    /// the budget (`qgail finetune --set`; e.g. `final_eval_episodes=20`).
    pub sets: Vec<String>,
}

impl FinetuneRequest {
    /// The gradient method's text form (`density-matrix` or `parameter-shift`).
    pub fn noise_method_name(&self) -> &'static str {
        match self.noise_method {
            NoiseMethod::DensityMatrix => "density-matrix",
            NoiseMethod::ParameterShift => "parameter-shift",
        }
    }
}

/// The default number of fine-tuning iterations.
pub const DEFAULT_ITERATIONS: usize = 10;

/// The file of a fine-tuned run that names its parent.
pub const PARENT: &str = "parent.json";

impl FinetuneRequest {
    /// A request for `parent` under `noise` with the defaults: exact density-matrix
    /// gradient, no shots, [`DEFAULT_ITERATIONS`], a directory beside the parent.
    pub fn new(parent: impl Into<PathBuf>, noise: impl Into<String>) -> Self {
        Self {
            parent: parent.into(),
            noise: noise.into(),
            noise_method: NoiseMethod::DensityMatrix,
            shots: 0,
            trajectories: 0,
            iterations: DEFAULT_ITERATIONS,
            out: None,
            experts_dir: None,
            sets: Vec::new(),
        }
    }
}

/// The fine-tuned run's config: the parent's under the request's device and budget.
pub fn finetune_config(parent: &GailConfig, req: &FinetuneRequest) -> Result<GailConfig> {
    if parent.policy.kind == PolicyKind::Mlp {
        bail!(BadInput::new(
            "the run's policy.kind = \"mlp\" has no circuit to fine-tune on a noisy device"
        ));
    }
    let mut cfg = parent.clone();
    cfg.policy.noise = req.noise.clone();
    cfg.policy.noise_method = req.noise_method;
    cfg.policy.shots = req.shots as usize;
    cfg.policy.noise_trajectories = req.trajectories;
    cfg.iterations = req.iterations;
    cfg.bc.epochs = 0;
    if !req.sets.is_empty() {
        cfg = crate::overrides::apply(&cfg, toml::Table::new(), &req.sets)?;
    }
    if cfg.iterations == 0 {
        bail!(BadInput::new("--iterations must be at least 1"));
    }
    if !cfg.policy.is_noisy() {
        bail!(BadInput::new(
            "--noise none: fine-tuning runs the policy on a noisy device; give a noise model"
        ));
    }
    cfg.validate()?;
    Ok(cfg)
}

/// Prepare the fine-tuned run: read the parent and its reported checkpoint, resolve the
/// config and the expert, create and lock the new run directory, write its `config.toml`
/// and `parent.json`. Train it with [`Launch::train`].
pub fn prepare(req: &FinetuneRequest, on_event: &mut dyn FnMut(Event)) -> Result<Launch> {
    crate::limits::check_rayon_env()?;
    let parent = RunDir::open(&req.parent)?;
    let parent_cfg = parent.read_config()?;
    let summary = parent.read_summary().with_context(|| {
        format!(
            "{}: not a finished run (fine-tuning starts from its reported policy)",
            parent.path.display()
        )
    })?;
    let mut cfg = finetune_config(&parent_cfg, req)?;
    // The value network and D come from the last checkpoint; the policy from the one the
    // run reports (a selected policy is kept without them).
    let (mut ckpt, last) = parent.load_checkpoint()?;
    let (iteration, which) = if summary.checkpoint == "selected" {
        let (sel, m) = parent.load_selected()?;
        ckpt.tensors.retain(|k, _| !k.starts_with("policy."));
        ckpt.tensors.extend(
            sel.tensors
                .into_iter()
                .filter(|(k, _)| k.starts_with("policy.")),
        );
        (m.iteration, "selected")
    } else {
        (last.iteration, "last")
    };
    let mut progress = |position, length, message: &str| {
        on_event(Event::ExpertProgress {
            position,
            length,
            message,
        })
    };
    let (expert, _) = pin_expert(&mut cfg, req.experts_dir.as_deref(), &mut progress)?;
    let run = match &req.out {
        Some(dir) => {
            if dir.join(super::run_dir::CONFIG).exists() {
                bail!(BadInput(format!(
                    "{} already holds a run; resume it with `qgail train --resume {}`, or choose another --out",
                    dir.display(),
                    dir.display()
                )));
            }
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
            let run = RunDir::at(dir.clone());
            run.lock()?;
            run
        }
        None => {
            let beside = parent.path.parent().unwrap_or(Path::new("."));
            RunDir::create(beside, &cfg.env, "qgail-finetune", cfg.seed)?
        }
    };
    run.write_config(&cfg)?;
    let abs = std::fs::canonicalize(&parent.path).unwrap_or_else(|_| parent.path.clone());
    run.write_parent(&Parent {
        run: abs.display().to_string(),
        config_hash: config_hash(&parent_cfg)?,
        iteration,
        checkpoint: which.into(),
    })?;
    Ok(Launch {
        cfg,
        expert,
        run,
        resume: false,
        stop: StopFlag::new(),
        tensorboard: None,
        init: Some(ckpt),
    })
}

/// [`prepare`] and [`Launch::train`]: the new run's directory and summary.
pub fn finetune(
    req: &FinetuneRequest,
    on_event: &mut (dyn FnMut(Event) + Send),
) -> Result<(PathBuf, Summary)> {
    let launch = prepare(req, on_event)?;
    let (run, summary) = launch.train(on_event)?;
    Ok((run.path, summary))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_config_takes_the_device_and_refuses_what_cannot_run() {
        let parent = GailConfig::from_toml_str("", "t", &["bc.epochs=3".into()]).unwrap();
        let mut req = FinetuneRequest::new("p", "depolarizing:0.01");
        req.iterations = 4;
        let cfg = finetune_config(&parent, &req).unwrap();
        assert_eq!(
            (cfg.iterations, cfg.bc.epochs, cfg.policy.noise.as_str()),
            (4, 0, "depolarizing:0.01")
        );
        let e = |req: &FinetuneRequest, p: &GailConfig| {
            finetune_config(p, req).unwrap_err().to_string()
        };
        let mut shots = req.clone();
        shots.shots = 100;
        assert!(e(&shots, &parent).contains("policy.shots"));
        shots.noise_method = NoiseMethod::ParameterShift;
        assert!(finetune_config(&parent, &shots).is_ok());
        let none = FinetuneRequest::new("p", "none");
        assert!(e(&none, &parent).contains("give a noise model"));
        let mut sets = req.clone();
        sets.sets = vec!["final_eval_episodes=7".into()];
        assert_eq!(
            finetune_config(&parent, &sets).unwrap().final_eval_episodes,
            7
        );
        sets.sets = vec!["ppo.nope=1".into()];
        assert!(e(&sets, &parent).contains("`ppo.nope`"));
        let mlp = GailConfig::from_toml_str("", "t", &["policy.kind=mlp".into()]).unwrap();
        assert!(e(&req, &mlp).contains("mlp"));
    }
}
