//! The study as a list of independent training jobs (`qgail train` command lines), one per
//! (variant of a preset, seed). A job's id names its run directory, so the same plan finds
//! its runs again wherever they were made (`--collect`).

use std::collections::BTreeSet;

use anyhow::{bail, Result};

use qgail_core::gail::config::GailConfig;

/// A figure or table of the study.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum)]
pub enum Figure {
    /// Figure 3: classic control, QGAIL vs GAIL (a–c) and the layer sweeps (d–f).
    Fig3,
    /// Figure 4: the quantum sensor, QFI per iteration and the controls.
    Fig4,
    /// Figure 5: parameter counts against observation dimension (no training).
    Fig5,
    /// `results.md`: every claim of the results section, with the controls it needs.
    Claims,
    /// Everything above (the main text; the appendix is `appendix`).
    All,
    /// Figure D1: Acrobot-v1 with one optimizer for every policy group.
    #[value(name = "figD1", alias = "figd1")]
    FigD1,
    /// Figure D2: gradient norms per group with trainable ZZ entanglers, no clipping.
    #[value(name = "figD2", alias = "figd2")]
    FigD2,
    /// Figure D3: the same with clipping (element-wise [−2, 2]; norm bound 3 on ent and λ).
    #[value(name = "figD3", alias = "figd3")]
    FigD3,
    /// Figure D4: the CQC policy on the dephasing sensor.
    #[value(name = "figD4", alias = "figd4")]
    FigD4,
    /// Figure D5: the QC policy on the sensors over L, λ fixed/trained and T ∈ {5, 10}.
    #[value(name = "figD5", alias = "figd5")]
    FigD5,
    /// Figures D1–D5 and the appendix rows of `results.md`.
    Appendix,
    /// The transfer study (paper appendix E): the noiseless policy on a noisy device,
    /// fine-tuned there, and trained there from scratch on the same shot budget
    /// (`transfer.md`, `figures/transfer.png`; the flags under "Transfer study").
    Transfer,
    /// The experts themselves on the reporting seeds (`qgail expert`, the claims about
    /// PPO, DQN and A3C+PPO; `results.md`'s "The experts"): not part of `all`.
    Experts,
}

impl Figure {
    /// Whether `self` is one of appendix D's figures.
    pub fn is_appendix(self) -> bool {
        matches!(
            self,
            Figure::FigD1 | Figure::FigD2 | Figure::FigD3 | Figure::FigD4 | Figure::FigD5
        )
    }

    /// The figures `self` stands for.
    pub fn expand(self) -> Vec<Figure> {
        match self {
            Figure::All => vec![Figure::Fig3, Figure::Fig4, Figure::Fig5, Figure::Claims],
            Figure::Appendix => vec![
                Figure::FigD1,
                Figure::FigD2,
                Figure::FigD3,
                Figure::FigD4,
                Figure::FigD5,
            ],
            f => vec![f],
        }
    }
}

pub use super::job::{FinetuneOf, Job, JobKind};
use super::main_text::{controls, improvements, main_cells, sweep, BC_ONLY};
pub use super::presets::{load_preset, Presets, CLASSIC, SENSORS};
pub use super::variant::Variant;

/// Where the plan reads presets and how long quick jobs run.
#[derive(Clone, Debug)]
pub struct PlanOptions {
    /// The presets.
    pub configs: Presets,
    pub seeds: Vec<u64>,
    /// Seeds of the appendix figures' own variants (D1–D5; the presets they share with the
    /// main figures keep `seeds`).
    pub appendix_seeds: Vec<u64>,
    /// Fewer iterations and a smaller sweep (`--quick`).
    pub quick: bool,
    /// Override every job's iterations (the test suite's smoke run).
    pub iterations: Option<usize>,
}

/// Iterations of a quick job: a tenth of the preset's budget, at least 2.
fn quick_iterations(cfg: &GailConfig) -> usize {
    (cfg.iterations / 10).max(2)
}

/// `v`, or the preset itself where `v`'s overrides leave the preset's config unchanged (a
/// warm-start row of a preset whose only departure is that warm start), so that the same
/// configuration is never trained twice under two names.
fn canonical(configs: &Presets, v: Variant) -> Result<Variant> {
    if v.sets.is_empty() {
        return Ok(Variant::preset(&v.preset));
    }
    let same = configs.load(&v.preset, &v.sets)? == configs.load(&v.preset, &[])?;
    Ok(if same { Variant::preset(&v.preset) } else { v })
}

/// [`main_cells`] of the task `stem`, its presets read from `opts`.
fn task_cells(opts: &PlanOptions, stem: &str) -> Result<Vec<Variant>> {
    let q = load_preset(&opts.configs, &format!("{stem}_qgail"))?;
    let g = load_preset(&opts.configs, &format!("{stem}_gail"))?;
    Ok(main_cells(stem, [&q, &g]))
}

/// Every variant the figures need (deduplicated; a variant that leaves its preset unchanged
/// is the preset, [`canonical`]).
pub fn variants(figures: &[Figure], opts: &PlanOptions) -> Result<Vec<Variant>> {
    let mut set = BTreeSet::new();
    for f in figures.iter().flat_map(|f| f.expand()) {
        match f {
            Figure::Fig3 => {
                for stem in CLASSIC {
                    set.extend(task_cells(opts, stem)?);
                    let cfg = load_preset(&opts.configs, &format!("{stem}_qgail"))?;
                    set.extend(sweep(&cfg, stem, opts.quick));
                }
            }
            Figure::Fig4 => {
                for stem in SENSORS {
                    set.extend(task_cells(opts, stem)?);
                }
            }
            Figure::Claims => {
                let mut sub = variants(&[Figure::Fig3, Figure::Fig4], opts)?;
                for stem in CLASSIC.iter().chain(SENSORS.iter()) {
                    let q = load_preset(&opts.configs, &format!("{stem}_qgail"))?;
                    sub.extend(controls(&q, stem)?);
                    if CLASSIC.contains(stem) {
                        sub.extend(super::claim_cells::classic(&q, stem)?);
                    } else {
                        sub.extend(super::claim_cells::sensor(stem));
                    }
                    for preset in [format!("{stem}_qgail"), format!("{stem}_gail")] {
                        let cfg = load_preset(&opts.configs, &preset)?;
                        sub.extend(improvements(&cfg, &preset));
                    }
                }
                set.extend(sub);
            }
            Figure::Fig5 | Figure::All | Figure::Appendix | Figure::Transfer | Figure::Experts => {}
            d => set.extend(appendix_variants(d)),
        }
    }
    let mut out = BTreeSet::new();
    for v in set {
        out.insert(canonical(&opts.configs, v)?);
    }
    Ok(out.into_iter().collect())
}

/// The variants of one of appendix D's figures (empty for the main figures).
fn appendix_variants(f: Figure) -> Vec<Variant> {
    use super::appendix as d;
    match f {
        Figure::FigD1 => d::d1(),
        Figure::FigD2 => d::d2_d3(false),
        Figure::FigD3 => d::d2_d3(true),
        Figure::FigD4 => d::d4(),
        Figure::FigD5 => d::d5(),
        _ => Vec::new(),
    }
}

/// The jobs: every variant on every seed (the appendix figures' own variants on the
/// appendix seeds), quick ones shortened.
pub fn jobs(figures: &[Figure], opts: &PlanOptions) -> Result<Vec<Job>> {
    if figures.contains(&Figure::Experts) {
        let others: Vec<Figure> = figures
            .iter()
            .copied()
            .filter(|f| *f != Figure::Experts)
            .collect();
        let mut all = jobs(&others, opts)?;
        all.extend(super::experts::jobs(&opts.seeds, opts.quick));
        return Ok(all);
    }
    let expanded: Vec<Figure> = figures.iter().flat_map(|f| f.expand()).collect();
    let (appendix, main): (Vec<Figure>, Vec<Figure>) =
        expanded.into_iter().partition(|f| f.is_appendix());
    let main_variants = variants(&main, opts)?;
    let mut planned: Vec<(Variant, &[u64])> = main_variants
        .iter()
        .map(|v| (v.clone(), opts.seeds.as_slice()))
        .collect();
    for v in variants(&appendix, opts)? {
        if !main_variants.contains(&v) {
            planned.push((v, opts.appendix_seeds.as_slice()));
        }
    }
    let mut out = BTreeSet::new();
    for (mut v, seeds) in planned {
        let bc_only = v.sets.iter().any(|s| s == BC_ONLY);
        let iterations = match (opts.iterations, opts.quick) {
            _ if bc_only => None,
            (Some(n), _) => Some(n),
            (None, true) => Some(quick_iterations(&load_preset(&opts.configs, &v.preset)?)),
            (None, false) => None,
        };
        if let Some(n) = iterations {
            v.sets.push(format!("iterations={n}"));
        }
        for &seed in seeds {
            out.insert(Job {
                id: v.job_id(seed),
                variant: v.clone(),
                seed,
                kind: JobKind::Train,
            });
        }
    }
    let jobs: Vec<Job> = out.into_iter().collect();
    for w in jobs.windows(2) {
        if w[0].id == w[1].id {
            bail!(
                "two different study cells share the job id {} ({:?} and {:?}): a plan bug",
                w[0].id,
                w[0].variant.sets,
                w[1].variant.sets
            );
        }
    }
    Ok(jobs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn opts(quick: bool) -> PlanOptions {
        PlanOptions {
            configs: Presets::Dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("configs")),
            seeds: vec![100, 101],
            appendix_seeds: vec![100],
            quick,
            iterations: None,
        }
    }

    #[test]
    fn the_sweep_reuses_the_preset_and_l1_is_encode_first() {
        let v = variants(&[Figure::Fig3], &opts(false)).unwrap();
        let cart: Vec<&Variant> = v.iter().filter(|v| v.preset == "cartpole_qgail").collect();
        // 5 layers × 2 λ and the preset (which departs from the paper's algorithm: it
        // selects its reported policy, so no sweep cell is the preset itself).
        assert_eq!(cart.len(), 11, "{cart:?}");
        assert!(cart
            .iter()
            .filter(|v| v.name != "preset")
            .all(|v| v.sets[0] == "select=last"));
        let l1 = cart.iter().find(|v| v.name == "L1-fixed").unwrap();
        assert!(l1
            .sets
            .contains(&"policy.convention=encode-first".to_string()));
        assert!(cart.iter().any(|v| v.name == "preset"));
        let jobs = jobs(&[Figure::Fig3], &opts(false)).unwrap();
        assert_eq!(jobs.len(), v.len() * 2);
        let ids: BTreeSet<&str> = jobs.iter().map(|j| j.id.as_str()).collect();
        assert_eq!(ids.len(), jobs.len(), "ids are unique");
    }

    #[test]
    fn quick_jobs_are_short_and_command_lines_quote() {
        let j = jobs(&[Figure::Fig4], &opts(true)).unwrap();
        // 2 sensors × (QGAIL, GAIL) × (the preset, its headline cell of the paper's
        // algorithm), on 2 seeds.
        assert_eq!(j.len(), 16);
        assert!(j
            .iter()
            .any(|j| j.id == "sensor_dephasing_gail__paper__s100"
                && j.variant.sets.contains(&"bc.epochs=0".to_string())
                && j.variant.sets.contains(&"expert_algo=auto".to_string())));
        assert!(j
            .iter()
            .any(|j| j.id == "sensor_dephasing_qgail__T5-L1-fixed__s100"
                && j.variant.sets.contains(&"bc.epochs=0".to_string())));
        assert!(j
            .iter()
            .all(|j| j.variant.sets.iter().any(|s| s.starts_with("iterations="))));
        let line = j[0].command_line(
            "qgail",
            &Presets::Dir("configs".into()),
            Path::new("out dir"),
        );
        assert!(line.contains("--config configs/"), "{line}");
        let built_in = j[0].command_line("qgail", &Presets::BuiltIn, Path::new("o"));
        assert!(
            built_in.contains(&format!("--config {} ", j[0].variant.preset)),
            "{built_in}"
        );
        assert!(line.contains("--run-dir 'out dir/runs/"), "{line}");
    }

    #[test]
    fn the_experts_target_plans_qgail_expert_jobs_only() {
        let j = jobs(&[Figure::Experts], &opts(false)).unwrap();
        assert_eq!(j.len(), super::super::experts::CELLS.len() * 2);
        assert!(j.iter().all(|j| matches!(j.kind, JobKind::Expert(_))));
        let a3c = j
            .iter()
            .find(|j| j.id == "expert__emission-a3c-paper__s101")
            .unwrap();
        assert_eq!(
            a3c.command_line("qgail", &Presets::BuiltIn, Path::new("o")),
            "qgail expert --env sensor-emission --algo a3c-ppo --seed 101 \
             --out o/runs/expert__emission-a3c-paper__s101/expert.npz --set preset=paper --quiet"
        );
        assert!(!Figure::All.expand().contains(&Figure::Experts));
        assert!(!Figure::Appendix.expand().contains(&Figure::Experts));
    }
}
