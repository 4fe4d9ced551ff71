//! What the transfer study measures: a run's reported policy evaluated on the noisy device
//! with S shots per measurement basis (the same episodes and seeds as `qgail eval --run DIR
//! --noise MODEL --shots S --episodes E`), kept as JSON under the study's `evals/` so that
//! a rerun or `--collect` reads it back, and a noisy run's device spending from its
//! `metrics.csv`.

use std::path::Path;

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};

use crate::device::level;
use crate::device::QuantumRun;
use qgail_core::failure::BadInput;
use qgail_core::gail::run_dir::{read_metrics, RunDir};
use qgail_core::gail::trained::final_eval_seed;
use qgail_core::noise::op::{NoisyDevice, NoisyGradient};
use qgail_core::noise::{NoiseModel, Simulation};

/// One evaluation of a policy on the device.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Measured {
    /// The run evaluated.
    pub run: String,
    pub noise: String,
    /// Shots per measurement basis and execution (0: exact expectations).
    pub shots: u64,
    pub episodes: usize,
    /// Mean over the episodes of the return (the final QFI for the sensor), and its
    /// standard error over episodes.
    pub mean: f64,
    pub std_err: f64,
    /// Circuit executions (one per environment step) and shots the evaluation spent.
    pub circuits: u64,
    pub shots_spent: u64,
    /// Measurement bases of the policy's circuit (shots per execution = `shots` × this).
    pub bases: u64,
}

/// Evaluate the run in `dir` under `noise` with `shots` (0: exact expectations), or read the evaluation back from
/// `file` when it is there for the same run, device and episodes.
pub fn measure(
    dir: &Path,
    noise: &str,
    shots: u64,
    episodes: usize,
    file: &Path,
) -> Result<Measured> {
    if let Ok(m) = read(file) {
        if m.run == dir.display().to_string()
            && m.noise == noise
            && m.shots == shots
            && m.episodes == episodes
        {
            return Ok(m);
        }
    }
    let qr = QuantumRun::open(dir)?;
    let model = NoiseModel::parse(noise)?;
    let exact = Simulation::density_matrix().with_seed(0);
    let sim = if shots == 0 {
        exact
    } else {
        exact.with_shots(shots)?
    };
    let policy = qr.noisy(model, sim);
    let cfg = &qr.run.cfg;
    let eps = qr.episodes(
        &policy,
        episodes,
        final_eval_seed(cfg),
        cfg.eval_deterministic,
    )?;
    let l = level(f64::NAN, &eps);
    // The shots one execution spends at one shot per basis: the number of bases.
    let one = Simulation::density_matrix().with_shots(1)?;
    let bases = NoisyDevice::new(model, one, NoisyGradient::ParameterShift)
        .map_err(BadInput)?
        .shots_per_execution(qr.parts.circuit());
    let circuits: u64 = eps.iter().map(|e| e.len() as u64).sum();
    let m = Measured {
        run: dir.display().to_string(),
        noise: noise.into(),
        shots,
        episodes,
        mean: l.mean,
        std_err: l.std_err,
        circuits,
        shots_spent: circuits * shots * bases,
        bases,
    };
    let text = serde_json::to_string_pretty(&m)?;
    qgail_core::output::write_file(file, text.as_bytes())?;
    Ok(m)
}

/// A measurement written before.
pub fn read(file: &Path) -> Result<Measured> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not an evaluation", file.display()))
}

/// What a noisy run spent on the device before its final evaluation, by its last
/// `metrics.csv` row: training executions, those the density-matrix gradient stands in
/// for, and the periodic evaluations' (`noise::ledger::Spent::device_circuits`); with the
/// iterations it ran.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spending {
    pub circuits: u64,
    pub iterations: usize,
    /// The cumulative count after the iteration before the last (0 for one iteration).
    pub before_last: u64,
}

/// [`Spending`] of the run in `dir`.
pub fn spending(dir: &Path) -> Result<Spending> {
    let run = RunDir::open(dir)?;
    let (names, rows) = read_metrics(&run)?;
    let col = |n: &str| names.iter().position(|x| x == n);
    let cols: Vec<usize> = [
        "q_train_circuits",
        "q_train_shortcut_circuits",
        "q_eval_circuits",
    ]
    .iter()
    .filter_map(|n| col(n))
    .collect();
    if cols.len() != 3 || rows.is_empty() {
        bail!(
            "{}: metrics.csv has no device counters (not a noisy run of this qgail?)",
            dir.display()
        );
    }
    let total = |r: &Vec<f64>| cols.iter().map(|&c| r[c]).sum::<f64>() as u64;
    let n = rows.len();
    Ok(Spending {
        circuits: total(&rows[n - 1]),
        iterations: n,
        before_last: if n > 1 { total(&rows[n - 2]) } else { 0 },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_measurement_round_trips_and_a_missing_file_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("m.json");
        assert!(read(&f).is_err());
        let m = Measured {
            run: "r".into(),
            noise: "depolarizing:0.1".into(),
            shots: 100,
            episodes: 2,
            mean: 1.5,
            std_err: 0.5,
            circuits: 10,
            shots_spent: 1000,
            bases: 1,
        };
        qgail_core::output::write_file(&f, serde_json::to_string(&m).unwrap().as_bytes()).unwrap();
        assert_eq!(read(&f).unwrap(), m);
        assert!(spending(dir.path()).is_err());
    }
}
