//! How small a circuit each task needs (C83, C85 of `docs/results/claims.md`): the shallowest
//! layer-sweep cell of each classic task whose IQM meets the task's level, against the
//! sensor's one-layer headline cell, in layers and in policy parameters per input
//! dimension. A statistic without an interval, so the verdicts follow [`pattern`].

use std::path::Path;

use anyhow::Result;

use super::claims::{Claim, Level};
use super::collect::{Results, RunResult};
use super::figures::headline_runs;
use super::main_text::sweep_name;
use super::plan::{load_preset, Job, Presets, CLASSIC, SENSORS};
use super::stats::iqm;
use super::verdict::pattern;

/// The shallowest circuit of a task that meets its level: its layers, policy parameters
/// per input dimension, and the runs of its cell (`None`: no cell meets the level).
struct Smallest {
    task: String,
    found: Option<(usize, f64)>,
    runs: usize,
}

/// Policy parameters per input dimension of a cell's runs (their first run's count).
fn per_input(runs: &[&RunResult], inputs: usize) -> f64 {
    runs.first()
        .map_or(f64::NAN, |r| r.summary.policy_params as f64 / inputs as f64)
}

/// Whether a cell's runs meet the level (their IQM, in the level's units).
fn meets(level: &Level, runs: &[&RunResult]) -> bool {
    !runs.is_empty() && iqm(&level.of(runs)) >= level.value
}

/// The words of one task's smallest circuit.
fn words(s: &Smallest) -> String {
    match s.found {
        Some((l, p)) => format!("{}: L = {l}, {p:.1} parameters per input", s.task),
        None => format!("{}: no cell meets the level", s.task),
    }
}

/// C83 and C85.
pub fn rows(jobs: &[Job], res: &Results, configs: &Presets, out: &Path) -> Result<Vec<Claim>> {
    let mut classic = Vec::new();
    for stem in CLASSIC {
        let preset = format!("{stem}_qgail");
        let cfg = load_preset(configs, &preset)?;
        let level = Level::of_task(&cfg, out)?;
        let inputs = qgail_core::tasks::task(&cfg.env)?.observation_space().dim();
        let mut s = Smallest {
            task: cfg.env.clone(),
            found: None,
            runs: usize::MAX,
        };
        'layers: for l in 1..=5 {
            for trained in [true, false] {
                let runs = res.of(jobs, &preset, &sweep_name(&cfg, &preset, l, trained));
                s.runs = s.runs.min(runs.len());
                if meets(&level, &runs) {
                    s.found = Some((l, per_input(&runs, inputs)));
                    break 'layers;
                }
            }
        }
        classic.push(s);
    }
    let mut sensors = Vec::new();
    for stem in SENSORS {
        let cfg = load_preset(configs, &format!("{stem}_qgail"))?;
        let level = Level::of_task(&cfg, out)?;
        let (q, _) = headline_runs(jobs, res, configs, stem)?;
        let inputs = qgail_core::tasks::task(&cfg.env)?.observation_space().dim();
        sensors.push(Smallest {
            task: cfg.env.clone(),
            found: meets(&level, &q).then(|| (cfg.policy.layers, per_input(&q, inputs))),
            runs: q.len(),
        });
    }
    let n = classic
        .iter()
        .chain(&sensors)
        .map(|s| s.runs)
        .min()
        .unwrap_or(0);
    let ours = classic
        .iter()
        .chain(&sensors)
        .map(words)
        .collect::<Vec<_>>()
        .join("; ");
    // A classic task that no cell of the sweep solves needs more than any found circuit.
    let below = |pick: fn(&(usize, f64)) -> f64| {
        sensors.iter().all(|s| {
            s.found.is_some_and(|f| {
                classic
                    .iter()
                    .all(|c| c.found.is_none_or(|g| pick(&f) < pick(&g)))
            })
        })
    };
    let fewer_layers = below(|f| f.0 as f64);
    let fewer_params = below(|f| f.1);
    Ok(vec![
        Claim {
            section: "C83 (5.2)".into(),
            says: "on quantum input QGAIL needs fewer parameters than on the classic tasks: the sensor's one-layer circuit that meets its level has fewer policy parameters per input dimension than the shallowest sweep cell that meets the level on each classic task".into(),
            ours: ours.clone(),
            verdict: pattern(fewer_params, n),
        },
        Claim {
            section: "C85 (6, D)".into(),
            says: "QML may suit quantum problems better: the sensor meets its level with fewer layers (L = 1, both noises) than the shallowest sweep cell that meets the level on each classic task".into(),
            ours,
            verdict: pattern(fewer_layers, n),
        },
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_task_without_a_solving_cell_says_so() {
        let s = Smallest {
            task: "CartPole-v1".into(),
            found: None,
            runs: 10,
        };
        assert_eq!(words(&s), "CartPole-v1: no cell meets the level");
        let t = Smallest {
            task: "sensor-dephasing".into(),
            found: Some((1, 6.375)),
            runs: 10,
        };
        assert_eq!(
            words(&t),
            "sensor-dephasing: L = 1, 6.4 parameters per input"
        );
        assert!(per_input(&[], 4).is_nan());
    }
}
