//! `metrics.csv`: one row per iteration, the [`MetricsRow`] columns then `grad_norm_<group>`.
//!
//! Non-finite values are written as `nan`, `inf` and `-inf` (never as empty cells: "not
//! evaluated this iteration" is `nan` too) and read back as such. Resuming keeps the rows
//! `1..=iteration` of the checkpoint and refuses a file that is missing or has fewer rows,
//! rather than silently starting the history again.

use std::collections::BTreeMap;
use std::sync::Arc;

use anyhow::{bail, Context, Result};

use super::lock::RunLock;
use serde::{Deserialize, Serialize};

use super::{RunDir, METRICS};

/// One iteration's metrics (fixed columns of `metrics.csv`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MetricsRow {
    pub iteration: usize,
    /// Environment steps so far (all copies).
    pub env_steps: u64,
    /// Wall seconds since the start of training (resumed runs continue the clock).
    pub wall_s: f64,
    /// Mean true return of the periodic evaluation (NaN when not evaluated this iteration).
    /// Never used for training.
    pub eval_return: f64,
    /// Mean true return of the training episodes that finished this iteration (NaN if none).
    pub train_return: f64,
    /// Mean final QFI of the finished training episodes (sensor only; NaN otherwise).
    pub qfi: f64,
    /// Discriminator BCE loss.
    pub disc_loss: f64,
    /// Mean D on expert pairs.
    pub d_expert: f64,
    /// Mean D on policy pairs.
    pub d_policy: f64,
    /// Mean expert reward e_t over the batch.
    pub expert_reward: f64,
    pub policy_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    pub approx_kl: f64,
    pub clip_fraction: f64,
    /// Seconds spent this iteration sampling (line 2), on D (line 3 and the relabelling),
    /// on the PPO/value update (lines 4–5) and on evaluation: where the time goes.
    pub collect_s: f64,
    pub disc_s: f64,
    pub update_s: f64,
    pub eval_s: f64,
    /// −mean log π(a_E|s_E) over the expert's pairs at the periodic evaluation (NaN
    /// otherwise): the model-selection score of [`crate::gail::select`].
    pub expert_nll: f64,
    /// The policy's most likely action against the expert's there: 1 − accuracy (discrete)
    /// or RMS distance (continuous).
    pub expert_mode_err: f64,
    /// Chamfer distance between the evaluation's visited states and the expert's (in units
    /// of the expert's per-coordinate spread; [`crate::gail::select`]).
    pub expert_state_dist: f64,
}

/// Appends rows to `metrics.csv` (holding the run directory's lock while it lives).
pub struct MetricsWriter {
    writer: csv::Writer<std::fs::File>,
    groups: Vec<String>,
    /// Further columns after the gradient norms (a noisy run's resource counts).
    extra: Vec<String>,
    _lock: Arc<RunLock>,
}

fn header(groups: &[String]) -> Vec<String> {
    let mut h: Vec<String> = [
        "iteration",
        "env_steps",
        "wall_s",
        "eval_return",
        "train_return",
        "qfi",
        "disc_loss",
        "d_expert",
        "d_policy",
        "expert_reward",
        "policy_loss",
        "value_loss",
        "entropy",
        "approx_kl",
        "clip_fraction",
        "collect_s",
        "disc_s",
        "update_s",
        "eval_s",
        "expert_nll",
        "expert_mode_err",
        "expert_state_dist",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    h.extend(groups.iter().map(|g| format!("grad_norm_{g}")));
    h
}

/// A cell: `digits` decimals, or `nan` / `inf` / `-inf`.
pub fn cell(x: f64, digits: usize) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{x:.digits$}")
    }
}

fn fields(r: &MetricsRow) -> Vec<String> {
    let f = |x: f64| cell(x, 6);
    let s = |x: f64| cell(x, 4);
    vec![
        r.iteration.to_string(),
        r.env_steps.to_string(),
        cell(r.wall_s, 3),
        f(r.eval_return),
        f(r.train_return),
        f(r.qfi),
        f(r.disc_loss),
        f(r.d_expert),
        f(r.d_policy),
        f(r.expert_reward),
        f(r.policy_loss),
        f(r.value_loss),
        f(r.entropy),
        f(r.approx_kl),
        f(r.clip_fraction),
        s(r.collect_s),
        s(r.disc_s),
        s(r.update_s),
        s(r.eval_s),
        f(r.expert_nll),
        f(r.expert_mode_err),
        f(r.expert_state_dist),
    ]
}

/// The rows `1..=last` of an existing `metrics.csv`; an error if the file is missing, has
/// fewer rows, or its rows are not the iterations 1, 2, … in order.
fn kept_rows(run: &RunDir, last: usize) -> Result<Vec<csv::StringRecord>> {
    let path = run.file(METRICS);
    if last == 0 {
        return Ok(Vec::new());
    }
    if !path.is_file() {
        bail!(
            "{} is missing but the checkpoint is at iteration {last}: resuming would lose the \
             run's history; restore the file, or start a new run",
            path.display()
        );
    }
    let mut rdr = csv::ReaderBuilder::new()
        .flexible(true)
        .from_path(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let mut kept = Vec::with_capacity(last.min(1 << 20));
    for rec in rdr.records() {
        let rec = rec.with_context(|| format!("{} is corrupt", path.display()))?;
        let expected = kept.len() + 1;
        let it = rec.get(0).unwrap_or("");
        if it.parse::<usize>().ok() != Some(expected) {
            bail!(
                "{} is corrupt: data row {expected} has iteration `{it}`, expected {expected} \
                 (the checkpoint is at iteration {last}); restore the file, or start a new run",
                path.display()
            );
        }
        kept.push(rec);
        if kept.len() == last {
            return Ok(kept);
        }
    }
    bail!(
        "{} is truncated: it has {} rows but the checkpoint is at iteration {last}; restore \
         the file, or start a new run",
        path.display(),
        kept.len()
    )
}

impl MetricsWriter {
    /// Start `metrics.csv`, or — when `resume_from` is `Some(iteration)` — keep its rows
    /// `1..=iteration` (refusing a missing or shorter file) and append after them. Takes
    /// the run directory's lock ([`RunDir::lock`]) first.
    pub fn open(run: &RunDir, groups: &[String], resume_from: Option<usize>) -> Result<Self> {
        Self::open_with(run, groups, &[], resume_from)
    }

    /// [`MetricsWriter::open`] with `extra` columns after the gradient norms, filled by
    /// [`MetricsWriter::write_with`].
    pub fn open_with(
        run: &RunDir,
        groups: &[String],
        extra: &[&str],
        resume_from: Option<usize>,
    ) -> Result<Self> {
        let lock = run.lock()?;
        let path = run.file(METRICS);
        let kept = match resume_from {
            Some(last) => kept_rows(run, last)?,
            None => Vec::new(),
        };
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut head = header(groups);
        head.extend(extra.iter().map(|s| s.to_string()));
        w.write_record(head)?;
        for rec in &kept {
            w.write_record(rec)?;
        }
        let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?;
        crate::output::write_file(&path, &bytes)?;
        let file = std::fs::OpenOptions::new().append(true).open(&path)?;
        let writer = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(file);
        Ok(Self {
            writer,
            groups: groups.to_vec(),
            extra: extra.iter().map(|s| s.to_string()).collect(),
            _lock: lock,
        })
    }

    /// Append one row; `grad_norms` maps group name → norm (a missing group is `nan`).
    pub fn write(&mut self, row: &MetricsRow, grad_norms: &BTreeMap<String, f64>) -> Result<()> {
        self.write_with(row, grad_norms, &BTreeMap::new())
    }

    /// [`MetricsWriter::write`] with the values of the extra columns (by name; a missing
    /// one is `nan`; whole numbers are written without decimals).
    pub fn write_with(
        &mut self,
        row: &MetricsRow,
        grad_norms: &BTreeMap<String, f64>,
        extra: &BTreeMap<String, f64>,
    ) -> Result<()> {
        let mut rec = fields(row);
        for g in &self.groups {
            rec.push(cell(grad_norms.get(g).copied().unwrap_or(f64::NAN), 6));
        }
        for e in &self.extra {
            let v = extra.get(e).copied().unwrap_or(f64::NAN);
            rec.push(cell(v, if v.fract() == 0.0 { 0 } else { 6 }));
        }
        self.writer.write_record(&rec)?;
        self.writer.flush()?;
        Ok(())
    }
}

/// Read `metrics.csv` back as (column names, rows of f64): `nan`, `inf` and `-inf` are
/// read as such, empty cells (written by earlier versions) as NaN.
pub fn read_metrics(run: &RunDir) -> Result<(Vec<String>, Vec<Vec<f64>>)> {
    let path = run.file(METRICS);
    let mut rdr = csv::ReaderBuilder::new()
        .flexible(true)
        .from_path(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let names = rdr.headers()?.iter().map(|s| s.to_string()).collect();
    let mut rows = Vec::new();
    for rec in rdr.records() {
        rows.push(rec?.iter().map(|c| c.parse().unwrap_or(f64::NAN)).collect());
    }
    Ok((names, rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_cells_round_trip() {
        let cells: Vec<String> = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1.5]
            .iter()
            .map(|&x| cell(x, 3))
            .collect();
        assert_eq!(cells, ["nan", "inf", "-inf", "1.500"]);
        let back: Vec<f64> = cells.iter().map(|c| c.parse().unwrap()).collect();
        assert!(back[0].is_nan());
        assert_eq!(&back[1..], &[f64::INFINITY, f64::NEG_INFINITY, 1.5]);
    }
}
