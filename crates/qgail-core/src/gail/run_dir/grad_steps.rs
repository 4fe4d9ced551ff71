//! `grad_steps.csv` (with `log_grad_steps = true`): the gradient norm of every optimizer group
//! at every PPO minibatch step, before clipping — one row per step, `iteration,step` and one
//! column per group. `metrics.csv` keeps only each iteration's mean and maximum, which hide
//! when within an iteration a spike happened (figures D2–D3 of the paper plot the steps).
//!
//! On resume the rows of iterations after the checkpoint are dropped, as `metrics.csv`'s are,
//! so the file always describes one uninterrupted run.

use anyhow::{bail, Context, Result};

use super::metrics::cell;
use super::RunDir;
use crate::rl::ppo::GroupNorms;

/// The file's name in a run directory.
pub const GRAD_STEPS: &str = "grad_steps.csv";

/// Appends one row per minibatch step to `grad_steps.csv`.
pub struct GradStepsWriter {
    writer: csv::Writer<std::fs::File>,
    groups: Vec<String>,
}

impl GradStepsWriter {
    /// Start the file, or with `resume_from = Some(iteration)` keep the rows of iterations
    /// `1..=iteration` and append after them (a missing file with a checkpoint past iteration
    /// 0 is an error: the run's history would have a hole). The caller holds the run's lock.
    pub fn open(run: &RunDir, groups: &[String], resume_from: Option<usize>) -> Result<Self> {
        let path = run.file(GRAD_STEPS);
        let last = resume_from.unwrap_or(0);
        let mut kept = Vec::new();
        if last > 0 {
            if !path.is_file() {
                bail!(
                    "{} is missing but the checkpoint is at iteration {last}: restore it, \
                     or resume with log_grad_steps = false in a new run",
                    path.display()
                );
            }
            let mut rdr = csv::Reader::from_path(&path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            for rec in rdr.records() {
                let rec = rec.with_context(|| format!("{} is corrupt", path.display()))?;
                match rec.get(0).and_then(|c| c.parse::<usize>().ok()) {
                    Some(it) if it <= last => kept.push(rec),
                    Some(_) => break,
                    None => bail!("{} is corrupt: a row without an iteration", path.display()),
                }
            }
        }
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut header = vec!["iteration".to_string(), "step".to_string()];
        header.extend(groups.iter().cloned());
        w.write_record(&header)?;
        for rec in &kept {
            w.write_record(rec)?;
        }
        let bytes = w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))?;
        crate::output::write_file(&path, &bytes)?;
        let file = std::fs::OpenOptions::new().append(true).open(&path)?;
        Ok(Self {
            writer: csv::WriterBuilder::new()
                .has_headers(false)
                .from_writer(file),
            groups: groups.to_vec(),
        })
    }

    /// The steps of iteration `iteration` (a group that was not stepped is `nan`).
    pub fn write(&mut self, iteration: usize, norms: &[GroupNorms]) -> Result<()> {
        let steps = norms.iter().map(|g| g.steps.len()).max().unwrap_or(0);
        for step in 0..steps {
            let mut rec = vec![iteration.to_string(), (step + 1).to_string()];
            for g in &self.groups {
                let v = norms
                    .iter()
                    .find(|n| &n.name == g)
                    .and_then(|n| n.steps.get(step).copied())
                    .unwrap_or(f64::NAN);
                rec.push(cell(v, 6));
            }
            self.writer.write_record(&rec)?;
        }
        self.writer.flush()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn norms(a: &[f64], b: &[f64]) -> Vec<GroupNorms> {
        [("var", a), ("value", b)]
            .iter()
            .map(|(n, s)| GroupNorms {
                name: n.to_string(),
                steps: s.to_vec(),
                ..Default::default()
            })
            .collect()
    }

    #[test]
    fn rows_per_step_and_resume_drops_later_iterations() -> Result<()> {
        let dir = tempfile::tempdir()?;
        let run = RunDir::create(dir.path(), "CartPole-v1", "qgail", 0)?;
        let groups = vec!["var".to_string(), "value".to_string()];
        let mut w = GradStepsWriter::open(&run, &groups, None)?;
        w.write(1, &norms(&[1.0, 2.0], &[3.0, 4.0]))?;
        w.write(2, &norms(&[5.0], &[6.0]))?;
        drop(w);
        let text = std::fs::read_to_string(run.file(GRAD_STEPS))?;
        assert_eq!(
            text,
            "iteration,step,var,value\n1,1,1.000000,3.000000\n1,2,2.000000,4.000000\n2,1,5.000000,6.000000\n"
        );
        let mut w = GradStepsWriter::open(&run, &groups, Some(1))?;
        w.write(2, &norms(&[7.0], &[8.0]))?;
        drop(w);
        let text = std::fs::read_to_string(run.file(GRAD_STEPS))?;
        assert!(
            text.ends_with("1,2,2.000000,4.000000\n2,1,7.000000,8.000000\n"),
            "{text}"
        );
        std::fs::remove_file(run.file(GRAD_STEPS))?;
        assert!(GradStepsWriter::open(&run, &groups, Some(1))
            .err()
            .unwrap()
            .to_string()
            .contains("is missing"));
        Ok(())
    }
}
