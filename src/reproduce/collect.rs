//! Reading a plan's finished runs back from their directories, wherever they were made: a
//! job's run is `<root>/runs/<id>` or `<root>/<id>` under any of the given roots.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Result};

use super::plan::Job;
use qgail_core::gail::config::GailConfig;
use qgail_core::gail::run_dir::{read_metrics, RunDir, Summary};

/// One finished run, as the figures need it.
#[derive(Clone, Debug)]
pub struct RunResult {
    pub dir: PathBuf,
    pub config: GailConfig,
    pub summary: Summary,
    /// Evaluated iterations: `(iteration, env_steps, mean evaluation return, QFI)` (QFI NaN
    /// for the classic tasks).
    pub evals: Vec<(usize, f64, f64, f64)>,
    /// Drawn from the evidence: its recorded replay of this run's policy (`Some(None)`: none
    /// recorded); `None` replays the checkpoint ([`RunResult::replay`]).
    pub recorded_replay: Option<Option<super::sidecar::Replay>>,
    /// Drawn from the evidence: its recorded gradient-step maxima; `None` reads
    /// `grad_steps.csv` ([`RunResult::grad_step_max`]).
    pub recorded_grad_step_max: Option<Option<Vec<Option<f64>>>>,
    /// The same over the groups figure D3's norm bounds apply to
    /// ([`RunResult::grad_step_max_bounded`]).
    pub recorded_grad_step_max_bounded: Option<Option<Vec<Option<f64>>>>,
}

impl RunResult {
    /// The figure of merit of the final evaluation: the final QFI on the sensor, else the
    /// mean return (100 episodes).
    /// A sensor run whose summary has no final QFI scores NaN, never its return.
    pub fn score(&self) -> f64 {
        if self.config.is_sensor() {
            self.summary.final_qfi.unwrap_or(f64::NAN)
        } else {
            self.summary.mean_return
        }
    }
}

/// The finished runs of a plan, the ids of the jobs that have none, and the runs that could
/// not be read (id, why).
#[derive(Clone, Debug, Default)]
pub struct Results {
    pub runs: BTreeMap<String, RunResult>,
    pub missing: Vec<String>,
    pub corrupt: Vec<(String, String)>,
    /// Drawn from the evidence: its recorded expert levels; `None` reads the experts cache
    /// ([`Results::expert_level`]).
    pub recorded_experts: Option<BTreeMap<String, f64>>,
    /// Drawn from the evidence: its recorded counts of the pairs the runs imitate; `None`
    /// reads the experts cache ([`Results::expert_pairs`]).
    pub recorded_expert_pairs: Option<BTreeMap<String, usize>>,
}

impl Results {
    /// The runs of `variant` (a job id without its seed), ordered by seed.
    pub fn of<'a>(&'a self, jobs: &'a [Job], preset: &str, name: &str) -> Vec<&'a RunResult> {
        let mut v: Vec<(u64, &RunResult)> = jobs
            .iter()
            .filter(|j| j.variant.preset == preset && j.variant.name == name)
            .filter_map(|j| self.runs.get(&j.id).map(|r| (j.seed, r)))
            .collect();
        v.sort_by_key(|(s, _)| *s);
        v.into_iter().map(|(_, r)| r).collect()
    }
}

fn load(dir: &Path) -> Result<RunResult> {
    let run = RunDir::open(dir)?;
    let config = run.read_config()?;
    let summary = run.read_summary()?;
    if config.is_sensor() && summary.final_qfi.is_none() {
        bail!(
            "{}: summary.json of a sensor run has no final_qfi",
            dir.display()
        );
    }
    let (names, rows) = read_metrics(&run)?;
    let col = |n: &str| names.iter().position(|x| x == n);
    let (Some(it), Some(steps), Some(ev), Some(q)) = (
        col("iteration"),
        col("env_steps"),
        col("eval_return"),
        col("qfi"),
    ) else {
        bail!("{}: metrics.csv lacks the expected columns", dir.display());
    };
    let evals = rows
        .iter()
        .filter(|r| r[ev].is_finite())
        .map(|r| (r[it] as usize, r[steps], r[ev], r[q]))
        .collect();
    Ok(RunResult {
        dir: dir.to_path_buf(),
        config,
        summary,
        evals,
        recorded_replay: None,
        recorded_grad_step_max: None,
        recorded_grad_step_max_bounded: None,
    })
}

/// The folder of job `id`'s run under `roots`: the first `<root>/runs/<id>` or `<root>/<id>`
/// that holds a `summary.json`.
pub fn find_run(id: &str, roots: &[PathBuf]) -> Option<PathBuf> {
    roots
        .iter()
        .flat_map(|r| [r.join("runs").join(id), r.join(id)])
        .find(|d| d.join(qgail_core::gail::run_dir::SUMMARY).is_file())
}

/// Find and read every job's run under `roots`.
pub fn collect(jobs: &[Job], roots: &[PathBuf]) -> Results {
    let mut out = Results::default();
    // An expert job records demonstrations, not a training run (`super::claims_experts`
    // reads those).
    let trained = jobs
        .iter()
        .filter(|j| !matches!(j.kind, super::plan::JobKind::Expert(_)));
    for job in trained {
        match find_run(&job.id, roots).map(|d| load(&d)) {
            Some(Ok(r)) => {
                out.runs.insert(job.id.clone(), r);
            }
            Some(Err(e)) => out.corrupt.push((job.id.clone(), format!("{e:#}"))),
            None => out.missing.push(job.id.clone()),
        }
    }
    out
}

/// Per evaluated iteration over several runs of one variant: `(env_steps, mean, std)` of
/// `pick(eval)`, using the iterations every run evaluated.
pub fn band(
    runs: &[&RunResult],
    pick: impl Fn(&(usize, f64, f64, f64)) -> f64,
) -> Vec<(f64, f64, f64)> {
    let Some(first) = runs.first() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for e in &first.evals {
        let vals: Vec<f64> = runs
            .iter()
            .filter_map(|r| r.evals.iter().find(|x| x.0 == e.0).map(&pick))
            .filter(|v| v.is_finite())
            .collect();
        if vals.len() == runs.len() {
            out.push((e.1, super::stats::mean(&vals), super::stats::std(&vals)));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sensor_run_without_a_final_qfi_scores_nan_never_its_return() {
        let sensor = GailConfig::from_toml_str("env = \"sensor-dephasing\"", "t", &[]).unwrap();
        let mut r = RunResult {
            dir: PathBuf::new(),
            config: sensor,
            summary: Summary {
                mean_return: -4.8178,
                final_qfi: None,
                ..Default::default()
            },
            evals: Vec::new(),
            recorded_replay: None,
            recorded_grad_step_max: None,
            recorded_grad_step_max_bounded: None,
        };
        assert!(r.score().is_nan());
        r.summary.final_qfi = Some(15.1);
        assert_eq!(r.score(), 15.1);
        r.config = GailConfig::default();
        assert_eq!(r.score(), -4.8178);
    }
}
