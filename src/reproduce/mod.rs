//! `qgail reproduce`: the paper's figures 3–5 and a table of its claims (`results.md`) from
//! one command, under the protocol of `docs/reproduce.md` — fixed budgets, reporting seeds
//! that choose nothing, statistics over seeds with confidence intervals.
//!
//! A study is a [`plan`] of independent `qgail train` jobs, run by the local [`executor`]
//! (a pool of processes; finished jobs are reused and interrupted ones resumed) or as a
//! [`slurm`] job array on a cluster (the same reuse and resume), read back
//! by [`collect`] from wherever the runs were made, and drawn by [`figures`] and [`claims`].
//! Its [`evidence`] (the runs' files and what else drawing reads, in one archive) redraws
//! the same figures and `results.md` byte for byte.

pub mod appendix;
pub mod claim_cells;
pub mod claims;
mod claims_ablations;
pub mod claims_d;
mod claims_d_dynamics;
mod claims_depth;
mod claims_experts;
mod claims_main;
mod claims_ours;
mod claims_refs;
mod claims_stability;
pub mod collect;
pub mod command;
pub mod cost;
pub mod evidence;
pub mod executor;
pub mod experts;
pub mod figures;
pub mod figures_d;
pub mod job;
pub mod main_text;
pub mod manifest;
pub mod plan;
pub mod presets;
pub mod references;
pub mod sidecar;
mod signals;
pub mod slurm;
pub mod spikes;
pub mod stats;
pub mod transfer;
pub mod variant;
pub mod verdict;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use qgail_core::failure::BadInput;
use qgail_core::gail::run_dir::RunLock;

use collect::{collect, Results};
use executor::{LocalExecutor, Outcome};
use plan::{jobs, Figure, Job, PlanOptions};
use sidecar::Recorded;

/// What `qgail reproduce` was asked to do.
#[derive(Clone, Debug)]
pub struct Options {
    pub figure: Figure,
    pub plan: PlanOptions,
    /// The study's folder: `runs/`, `logs/`, `figures/`, `results.md`.
    pub out: PathBuf,
    /// Processes at once.
    pub jobs: usize,
    /// Submit the jobs as a Slurm job array instead of running them here.
    pub slurm: Option<slurm::SlurmOptions>,
    /// Draw from these folders' runs instead of training.
    pub collect: Vec<PathBuf>,
    /// The `qgail` binary for the jobs.
    pub exe: PathBuf,
    /// Draw from this evidence archive ([`evidence`]) instead of training.
    pub from_evidence: Option<PathBuf>,
    /// After drawing, write the study's evidence to this archive.
    pub evidence: Option<PathBuf>,
    /// The command line `results.md` names ([`command::study_command`]).
    pub command: String,
}

/// What a study did.
#[derive(Clone, Debug, Default)]
pub struct Report {
    pub trained: usize,
    pub reused: usize,
    pub failed: Vec<(String, String)>,
    pub missing: Vec<String>,
    /// Runs found but not readable: (job id, why).
    pub corrupt: Vec<(String, String)>,
    pub wall_seconds: f64,
    /// CPU seconds of the jobs trained now (sum of their wall times at one thread each).
    pub job_seconds: f64,
    pub written: Vec<PathBuf>,
    /// Runs in the evidence written (`--evidence`).
    pub evidence_runs: usize,
    /// Sensor runs the evidence could not replay (id, why).
    pub unreplayed: Vec<(String, String)>,
}

/// The plan of `opts` as `(jobs, shell command lines)`.
pub fn plan_lines(opts: &Options) -> Result<(Vec<Job>, Vec<String>)> {
    let jobs = jobs(&[opts.figure], &opts.plan)?;
    let exe = opts.exe.display().to_string();
    let lines = jobs
        .iter()
        .map(|j| j.command_line(&exe, &opts.plan.configs, &opts.out))
        .collect();
    Ok((jobs, lines))
}

/// `results.md`: the main claims from the main plan's runs and appendix D's from the
/// appendix plan's, both read from `roots` (whichever command trained them).
fn write_results(
    opts: &Options,
    roots: &[PathBuf],
    recorded: Option<&Recorded>,
) -> Result<PathBuf> {
    let cfgs = &opts.plan.configs;
    let main_jobs = jobs(&[Figure::Claims], &opts.plan)?;
    let main = collect_with(&main_jobs, roots, recorded);
    let c = claims::claims(&main_jobs, &main, cfgs, &opts.out)?;
    let sel = claims::selection(cfgs)?;
    let seeds = &opts.plan.seeds;
    // The study's manifest: in a folder collected from, else in the study folder.
    let frozen = roots
        .iter()
        .chain(std::iter::once(&opts.out))
        .find_map(|d| manifest::Manifest::read(d));
    let mut text = claims::markdown(
        &c,
        &opts.command,
        seeds,
        &main.missing,
        opts.plan.quick,
        &sel,
        frozen.as_ref(),
    );
    let app_jobs = jobs(&[Figure::Appendix], &opts.plan)?;
    let app = collect_with(&app_jobs, roots, recorded);
    let d = claims_d::claims(&app_jobs, &app, cfgs, &opts.out)?;
    text.push_str(&claims::appendix_markdown(
        &d,
        &opts.plan.appendix_seeds,
        &app.missing,
    ));
    // The measured cost: every run's own wall time (one thread each), main and appendix.
    let mut seconds = std::collections::BTreeMap::new();
    for (id, r) in main.runs.iter().chain(app.runs.iter()) {
        seconds.insert(id.clone(), r.summary.wall_seconds);
    }
    if opts.figure == Figure::Experts {
        let (e, missing) = claims_experts::claims(seeds, roots, cfgs, &opts.out)?;
        let frozen = roots
            .iter()
            .chain(std::iter::once(&opts.out))
            .find_map(|d| manifest::Manifest::read_from(d, manifest::EXPERTS_MANIFEST));
        text.push_str(&claims_experts::markdown(
            &e,
            seeds,
            &missing,
            frozen.as_ref(),
        ));
    }
    text.push_str(&claims::cost_markdown(
        seconds.len(),
        seconds.values().sum(),
    ));
    let p = opts.out.join("results.md");
    qgail_core::output::write_file(&p, text.as_bytes())?;
    Ok(p)
}

/// [`collect`], answering from `recorded` where drawn from the evidence.
fn collect_with(jobs: &[Job], roots: &[PathBuf], recorded: Option<&Recorded>) -> Results {
    let mut res = collect(jobs, roots);
    if let Some(r) = recorded {
        r.attach(&mut res);
    }
    res
}

/// Whether `figures` draws `results.md` (`experts` with its section "The experts").
fn draws_results(opts: &Options) -> bool {
    opts.figure.expand().contains(&Figure::Claims)
        || matches!(opts.figure, Figure::Appendix | Figure::Experts)
}

/// The jobs whose runs the evidence of `opts` carries: the figure's, and where it draws
/// `results.md`, the main and the appendix plan's (which `results.md` reads).
fn evidence_jobs(opts: &Options) -> Result<Vec<Job>> {
    let mut figs = vec![opts.figure];
    if draws_results(opts) {
        figs.extend([Figure::Claims, Figure::Appendix]);
    }
    jobs(&figs, &opts.plan)
}

/// Write the evidence of the study drawn from `roots` to `file`.
fn write_evidence(
    opts: &Options,
    file: &Path,
    roots: &[PathBuf],
    recorded: Option<&Recorded>,
    report: &mut Report,
) -> Result<()> {
    let ev_jobs = evidence_jobs(opts)?;
    let res = collect_with(&ev_jobs, roots, recorded);
    // Expert levels of every preset a figure could draw, whichever figure this is.
    let presets_of = jobs(&[Figure::All, Figure::Appendix], &opts.plan)?;
    let g = evidence::files(
        &ev_jobs,
        roots,
        &res,
        &opts.out,
        &presets_of,
        &opts.plan.configs,
    )?;
    evidence::write(file, &g.files)?;
    report.evidence_runs = g.runs;
    report.unreplayed = g.unreplayed;
    report.written.push(file.to_path_buf());
    Ok(())
}

/// Whether `root` holds a finished run where `collect` looks: `root/runs/<id>/` or
/// `root/<id>/` with a `summary.json`.
fn holds_runs(root: &Path) -> bool {
    [root.join("runs"), root.to_path_buf()].iter().any(|d| {
        std::fs::read_dir(d).is_ok_and(|entries| {
            entries
                .flatten()
                .any(|e| e.path().join(qgail_core::gail::run_dir::SUMMARY).is_file())
        })
    })
}

/// The lock file of a study's folder.
pub const STUDY_LOCK: &str = "study.lock";

/// Lock the study's folder `out` (made if missing) for this process: two processes on one
/// `--out` would interleave its logs and figures, so the second stops at once, naming the
/// first one's pid. The lock is never followed through a symbolic link.
pub fn lock_study(out: &Path) -> Result<RunLock> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    RunLock::acquire_file(
        &out.join(STUDY_LOCK),
        &format!("the study {}", out.display()),
    )
}

/// Run (or collect) the study and write its figures and `results.md`; the study's folder is
/// locked meanwhile ([`lock_study`]).
pub fn run(opts: &Options, progress: &mut dyn FnMut(u64, u64, &str)) -> Result<Report> {
    let t0 = Instant::now();
    let figures = opts.figure.expand();
    let (jobs, _) = plan_lines(opts)?;
    if opts.figure == Figure::Experts && (opts.evidence.is_some() || opts.from_evidence.is_some()) {
        bail!(BadInput(
            "the evidence does not carry expert jobs yet: drop --evidence and --from-evidence from `reproduce experts`".into()
        ));
    }
    let _lock = lock_study(&opts.out)?;
    let mut report = Report::default();
    // Drawn from the evidence: its runs unpacked here (removed when drawn) and its records.
    let mut unpacked = None;
    let mut recorded = None;
    let roots = if let Some(file) = &opts.from_evidence {
        let ev = evidence::Evidence::open(file).map_err(|e| BadInput(e.to_string()))?;
        let tmp = tempfile::Builder::new()
            .prefix("qgail-evidence-")
            .tempdir()
            .context("cannot make a temporary folder to unpack the evidence into")?;
        ev.unpack(tmp.path(), &opts.out)?;
        recorded = Some(ev.recorded);
        let roots = vec![tmp.path().to_path_buf()];
        unpacked = Some(tmp);
        roots
    } else if opts.collect.is_empty() {
        // The experts keep a manifest of their own (their cells' commands).
        if !opts.plan.quick {
            let file = match opts.figure {
                Figure::Experts => manifest::EXPERTS_MANIFEST,
                _ => manifest::MANIFEST,
            };
            manifest::Manifest::of(&jobs, &opts.plan.configs)?.record_as(&opts.out, file)?;
        }
        let outcomes = match &opts.slurm {
            Some(s) => slurm::SlurmExecutor {
                exe: opts.exe.clone(),
                configs: opts.plan.configs.clone(),
                out: opts.out.clone(),
                opts: s.clone(),
                poll: std::time::Duration::from_secs(1),
            }
            .run(&jobs, progress)?,
            None => LocalExecutor {
                exe: opts.exe.clone(),
                configs: opts.plan.configs.clone(),
                out: opts.out.clone(),
                jobs: opts.jobs,
            }
            .run(&jobs, progress)?,
        };
        for (job, outcome) in outcomes {
            match outcome {
                Outcome::Reused => report.reused += 1,
                Outcome::Trained(s) => {
                    report.trained += 1;
                    report.job_seconds += s;
                }
                Outcome::Failed(why) => report.failed.push((job.id, why)),
            }
        }
        vec![opts.out.clone()]
    } else {
        for root in &opts.collect {
            if !root.is_dir() {
                bail!(BadInput(format!(
                    "--collect {}: not a directory of runs (a study's --out, or a folder of run directories)",
                    root.display()
                )));
            }
        }
        opts.collect.clone()
    };
    if !opts.collect.is_empty() && !roots.iter().any(|r| holds_runs(r)) {
        bail!(BadInput(format!(
            "--collect: no finished run (a directory with summary.json) under {}; nothing to draw",
            roots
                .iter()
                .map(|r| r.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    let res = collect_with(&jobs, &roots, recorded.as_ref());
    report.missing = res.missing.clone();
    report.corrupt = res.corrupt.clone();
    let dir = opts.out.join("figures");
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let (cfgs, seeds, quick) = (&opts.plan.configs, &opts.plan.seeds, opts.plan.quick);
    let label = figures::seeds_label(quick, &opts.plan.appendix_seeds);
    let png = |name: &str| dir.join(format!("{name}.png"));
    for f in &figures {
        let path = match f {
            Figure::Fig3 => {
                figures::fig3(&png("fig3"), &jobs, &res, cfgs, seeds, quick)?;
                png("fig3")
            }
            Figure::Fig4 => {
                figures::fig4(&png("fig4"), &jobs, &res, cfgs, &opts.out, seeds, quick)?;
                png("fig4")
            }
            Figure::Fig5 => {
                figures::fig5(&png("fig5"), cfgs)?;
                png("fig5")
            }
            Figure::FigD1 => {
                figures_d::fig_d1(&png("figD1"), &jobs, &res, cfgs, &label)?;
                png("figD1")
            }
            Figure::FigD2 | Figure::FigD3 => {
                let (name, clipped) = if *f == Figure::FigD2 {
                    ("figD2", false)
                } else {
                    ("figD3", true)
                };
                figures_d::fig_d2(&png(name), &jobs, &res, clipped, &label)?;
                png(name)
            }
            Figure::FigD4 => {
                figures_d::fig_d4(&png("figD4"), &jobs, &res, cfgs, &opts.out, &label)?;
                png("figD4")
            }
            Figure::FigD5 => {
                figures_d::fig_d5(&png("figD5"), &jobs, &res, cfgs, &opts.out, &label)?;
                png("figD5")
            }
            Figure::Claims => continue,
            Figure::All | Figure::Appendix | Figure::Transfer | Figure::Experts => continue,
        };
        report.written.push(path);
    }
    if draws_results(opts) {
        report
            .written
            .push(write_results(opts, &roots, recorded.as_ref())?);
    }
    if let Some(file) = &opts.evidence {
        write_evidence(opts, file, &roots, recorded.as_ref(), &mut report)?;
    }
    drop(unpacked);
    report.wall_seconds = t0.elapsed().as_secs_f64();
    if !report.failed.is_empty() {
        let list: Vec<String> = report
            .failed
            .iter()
            .map(|(id, why)| format!("{id} ({why})"))
            .collect();
        bail!(
            "{} of {} jobs failed (logs in {}): {}",
            report.failed.len(),
            jobs.len(),
            opts.out.join("logs").display(),
            list.join("; ")
        );
    }
    Ok(report)
}
