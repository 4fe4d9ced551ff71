//! `qgail reproduce transfer`: the paper's transfer proposal (appendix E: train on a
//! classical computer, fine-tune on the noisy device) as a study. For each preset, tuning
//! seed and depolarizing strength p (with the readout error):
//!
//! - (a) *transferred*: the noiselessly trained parent evaluated on the device;
//! - (b) *fine-tuned*: the parent fine-tuned on the device for K iterations
//!   (`gail::finetune`);
//! - (c) *from scratch*: the paper's algorithm trained on the device from a fresh start,
//!   stopped by its device budget (`budget_circuits`) at the circuit executions (a) and (b)
//!   spent together — never by its return;
//!
//! each evaluated on the device with S shots per measurement basis for each shot budget S,
//! and reported as score against device shots spent ([`table`], [`figure`]).
//!
//! What "shot budget" means here (`docs/noise.md`, "Transfer study"): S shots per
//! measurement basis for every circuit execution. The evaluations sample S shots. Training
//! in (b) and (c) uses the exact density-matrix gradient — a simulator's shortcut, with exact
//! expectations — and is charged what a device would have spent on it: every execution the
//! run made plus those the parameter-shift rule would have needed for the same gradients
//! (`noise::ledger`), S shots per basis each. S therefore changes the evaluations and the
//! charge, not the training; (c)'s budget in executions is the same at every S.
//!
//! The jobs are the reproduce machinery's ([`crate::reproduce::plan::Job`], run by the local
//! executor: finished runs are reused, interrupted ones resumed); the evaluations are kept
//! under `evals/` ([`measure`]).

pub mod cells;
pub mod figure;
pub mod measure;
mod options;
pub mod table;

pub use options::{TransferOptions, MAX_TUNING_SEED, PRESETS};

use std::path::{Path, PathBuf};

use anyhow::{bail, Result};

use cells::{cells, scratch_budget, Arm, Cell};
use measure::{measure, spending, Measured};
use table::{rows, Point};

use crate::reproduce::executor::{LocalExecutor, Outcome};
use crate::reproduce::plan::Job;

/// What the study did and wrote.
#[derive(Clone, Debug, Default)]
pub struct TransferReport {
    pub trained: usize,
    pub reused: usize,
    pub measured: usize,
    pub failed: Vec<(String, String)>,
    /// Cells (preset, p, seed) without all three arms.
    pub missing: Vec<String>,
    pub written: Vec<PathBuf>,
}

fn run_jobs(
    exec: &LocalExecutor,
    jobs: &[Job],
    report: &mut TransferReport,
    progress: &mut dyn FnMut(u64, u64, &str),
) -> Result<()> {
    for (job, outcome) in exec.run(jobs, progress)? {
        match outcome {
            Outcome::Reused => report.reused += 1,
            Outcome::Trained(_) => report.trained += 1,
            Outcome::Failed(why) => report.failed.push((job.id, why)),
        }
    }
    Ok(())
}

/// The study's folder layout: a run's directory.
fn run_dir(out: &Path, id: &str) -> PathBuf {
    out.join("runs").join(id)
}

fn finished(out: &Path, id: &str) -> bool {
    run_dir(out, id)
        .join(qgail_core::gail::run_dir::SUMMARY)
        .is_file()
}

/// Evaluate (or read back) `arm` of `cell` at every shot budget; `None` where its run is
/// missing.
fn measure_arm(
    opts: &TransferOptions,
    out: &Path,
    cell: &Cell,
    arm: Arm,
    evaluate: bool,
) -> Result<Option<Vec<Measured>>> {
    let id = cell.run_id(arm, opts);
    if !finished(out, &id) {
        return Ok(None);
    }
    let mut v = Vec::new();
    for s in opts.evaluated_shots() {
        let file = out.join("evals").join(cell.eval_file(arm, s, opts));
        let m = if evaluate {
            measure(
                &run_dir(out, &id),
                &cell.noise(opts),
                s,
                opts.episodes_for(&cell.preset),
                &file,
            )?
        } else {
            match measure::read(&file) {
                Ok(m) => m,
                Err(_) => return Ok(None),
            }
        };
        v.push(m);
    }
    Ok(Some(v))
}

/// Run the study into `out` (train and evaluate what is missing), or with `collect_only`
/// read what is there; then write `transfer.csv`, `transfer.md` and `figures/transfer.png`.
pub fn run(
    opts: &TransferOptions,
    out: &Path,
    exe: &Path,
    collect_only: bool,
    progress: &mut dyn FnMut(u64, u64, &str),
) -> Result<TransferReport> {
    opts.validate()?;
    let _lock = crate::reproduce::lock_study(out)?;
    let exec = LocalExecutor {
        exe: exe.to_path_buf(),
        configs: opts.configs.clone(),
        out: out.to_path_buf(),
        jobs: 1,
    };
    let all = cells(opts);
    let mut report = TransferReport::default();
    if !collect_only {
        // One parent per (preset, seed), shared by the strengths.
        let mut parents: Vec<Job> = all.iter().map(|c| c.parent(opts)).collect();
        parents.sort();
        parents.dedup();
        run_jobs(&exec, &parents, &mut report, progress)?;
        let b: Vec<Job> = all
            .iter()
            .filter(|c| finished(out, &c.parent(opts).id))
            .map(|c| c.finetuned(opts))
            .collect();
        run_jobs(&exec, &b, &mut report, progress)?;
        let mut c_jobs = Vec::new();
        for c in &all {
            let (Some(a), true) = (
                measure_arm(opts, out, c, Arm::Transferred, true)?,
                finished(out, &c.finetuned(opts).id),
            ) else {
                continue;
            };
            report.measured += a.len();
            let fine = spending(&run_dir(out, &c.finetuned(opts).id))?;
            // The device's evaluations only: the exact one is the simulator's reference.
            let circuits: Vec<u64> = a
                .iter()
                .filter(|m| m.shots > 0)
                .map(|m| m.circuits)
                .collect();
            c_jobs.push(c.scratch(opts, Some(scratch_budget(&circuits, fine.circuits))));
        }
        run_jobs(&exec, &c_jobs, &mut report, progress)?;
        for c in &all {
            for arm in [Arm::FineTuned, Arm::Scratch] {
                if let Some(m) = measure_arm(opts, out, c, arm, true)? {
                    report.measured += m.len();
                }
            }
        }
    }
    let (points, missing) = gather(opts, out, &all)?;
    report.missing = missing;
    write_outputs(opts, out, &points, &mut report)?;
    if !report.failed.is_empty() {
        let list: Vec<String> = report
            .failed
            .iter()
            .map(|(id, why)| format!("{id} ({why})"))
            .collect();
        bail!(
            "{} jobs failed (logs in {}): {}",
            list.len(),
            out.join("logs").display(),
            list.join("; ")
        );
    }
    Ok(report)
}

/// The measured points of every cell with all three arms, and the cells without.
fn gather(opts: &TransferOptions, out: &Path, all: &[Cell]) -> Result<(Vec<Point>, Vec<String>)> {
    let (mut points, mut missing) = (Vec::new(), Vec::new());
    for c in all {
        let arms: Vec<Option<Vec<Measured>>> = Arm::ALL
            .iter()
            .map(|&arm| measure_arm(opts, out, c, arm, false))
            .collect::<Result<_>>()?;
        let [Some(a), Some(b), Some(sc)] = [arms[0].clone(), arms[1].clone(), arms[2].clone()]
        else {
            missing.push(format!("{} p = {} seed {}", c.preset, c.p, c.seed));
            continue;
        };
        let fine = spending(&run_dir(out, &c.finetuned(opts).id))?;
        let scratch = spending(&run_dir(out, &c.scratch(opts, None).id))?;
        for (k, s) in opts.evaluated_shots().into_iter().enumerate() {
            let per = (s * a[k].bases) as f64;
            let mut pt = |arm, m: &Measured, spent: f64, iterations| {
                points.push(Point {
                    cell: c.clone(),
                    shots: s,
                    arm,
                    score: m.mean,
                    spent,
                    iterations,
                })
            };
            pt(Arm::Transferred, &a[k], a[k].shots_spent as f64, 0);
            pt(
                Arm::FineTuned,
                &b[k],
                a[k].shots_spent as f64 + fine.circuits as f64 * per,
                fine.iterations,
            );
            pt(
                Arm::Scratch,
                &sc[k],
                scratch.circuits as f64 * per,
                scratch.iterations,
            );
        }
    }
    Ok((points, missing))
}

/// `transfer.csv`, `transfer.md` and `figures/transfer.png` from `points`.
fn write_outputs(
    opts: &TransferOptions,
    out: &Path,
    points: &[Point],
    report: &mut TransferReport,
) -> Result<()> {
    let noiseless = |c: &Cell| {
        qgail_core::gail::run_dir::RunDir::open(&run_dir(out, &c.parent(opts).id))
            .and_then(|r| r.read_summary())
            .map_or(f64::NAN, |s| {
                if c.preset.starts_with("sensor") {
                    s.final_qfi.unwrap_or(f64::NAN)
                } else {
                    s.mean_return
                }
            })
    };
    let rows = rows(points, &noiseless);
    let csv = out.join("transfer.csv");
    qgail_core::output::write_file(&csv, table::csv(&rows).as_bytes())?;
    let md = out.join("transfer.md");
    qgail_core::output::write_file(&md, table::markdown(&rows, &report.missing).as_bytes())?;
    let dir = out.join("figures");
    std::fs::create_dir_all(&dir)?;
    let png = dir.join("transfer.png");
    let presets: Vec<(String, String)> = opts
        .presets
        .iter()
        .map(|p| {
            let y = if p.starts_with("sensor") {
                "final QFI under the device"
            } else {
                "return under the device"
            };
            (p.clone(), y.to_string())
        })
        .collect();
    let seeds: Vec<String> = opts.seeds.iter().map(|s| s.to_string()).collect();
    let note = vec![
        format!("K = {} fine-tuning iterations", opts.iterations),
        format!("readout error {} in every model", opts.readout),
        format!("tuning seeds {}", seeds.join(", ")),
        "training: exact density-matrix gradient,".into(),
        "charged as parameter-shift executions".into(),
    ];
    figure::draw(
        &png,
        "Transfer: noiseless policy, fine-tuned, from scratch",
        &rows,
        &presets,
        &opts.shots,
        &opts.strengths,
        &note,
    )?;
    report.written.extend([csv, md, png]);
    Ok(())
}
