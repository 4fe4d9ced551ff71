//! What a study costs: seconds per iteration of each preset on the machine the project is
//! developed on, and the estimate `qgail reproduce --plan` prints.

use anyhow::Result;

use super::plan::{load_preset, Job, JobKind, Presets};

/// Seconds per iteration of each preset at one thread on the 2-core machine this project
/// is developed on, two jobs at a time (as `--jobs 2` runs them): the median over tuning
/// seeds 0–4 of each run's wall time at the preset's budget divided by its iterations
/// (periodic and final evaluation, expert loading and the warm start included), the new
/// binary's runs of `python3 scripts/bench-presets.py OLD NEW --seeds 0 1 2 3 4 --jobs 2`
/// (the benchmark and a measured sample of jobs against these estimates:
/// `docs/results/speed.md`).
const SECONDS_PER_ITERATION: [(&str, f64); 15] = [
    ("cartpole_qgail", 0.033),
    ("cartpole_gail", 0.044),
    ("mountaincar_qgail", 0.072),
    ("mountaincar_gail", 0.068),
    ("acrobot_qgail", 0.049),
    ("acrobot_gail", 0.039),
    ("sensor_dephasing_qgail", 0.042),
    ("sensor_dephasing_gail", 0.040),
    ("sensor_emission_qgail", 0.039),
    ("sensor_emission_gail", 0.035),
    // Not in the benchmark: its four layers in `scripts/layer-cost.py` (below).
    ("sensor_dephasing_cqc", 0.042),
    // Not in the benchmark: one job at a time, seeds 0–4 (docs/results/multiqubit-sensing.md).
    ("sensor_dephasing_n2_qgail", 0.095),
    ("sensor_dephasing_n2_gail", 0.097),
    // Not in the benchmark: one job at a time beside a compilation, seeds 0–4 (wall seconds /
    // 200 iterations, docs/results/multiparameter-sensing.md), so likely an overestimate.
    ("sensor_dephasing_mp_qgail", 0.251),
    ("sensor_dephasing_mp_gail", 0.193),
];

/// Extra seconds per iteration for each variational layer a variant adds to (or removes
/// from) its preset's (`policy.layers=`), and a one-off step for leaving one layer. Measured
/// by `python3 scripts/layer-cost.py BIN` as the per-iteration cost at two depths (30
/// iterations, seeds 0 and 1 side by side, `--set bc.epochs=0`): the sensor's QC policy at
/// L = 4 and L = 10 (8 qubits: 0.30 and 0.72 s; at L = 1 its circuit is a product state and
/// cheaper than the slope extrapolates, hence the step: 0.30 = 0.042 + 3 × 0.07 + 0.05), the
/// CQC policy at L = 4 and 10, Acrobot at L = 2 and 6, CartPole at 3 and 8, MountainCar at 4
/// and 5. A preset not listed adds nothing.
const SECONDS_PER_LAYER: [(&str, f64, f64); 6] = [
    ("sensor_dephasing_qgail", 0.07, 0.05),
    ("sensor_emission_qgail", 0.07, 0.05),
    ("sensor_dephasing_cqc", 0.006, 0.0),
    ("acrobot_qgail", 0.011, 0.0),
    ("cartpole_qgail", 0.006, 0.0),
    ("mountaincar_qgail", 0.004, 0.0),
];

/// Wall seconds of one expert job of each cell (`super::experts::CELLS`), tuning seed 0, one
/// job at a time at one thread beside the training study on the 2-core development machine
/// (so likely overestimates), recording the 100 episodes included:
/// `RAYON_NUM_THREADS=1 /usr/bin/time qgail expert --env E --algo A [--set …] --seed 0
/// --out X.npz --quiet`.
const EXPERT_SECONDS: [(&str, f64); 8] = [
    ("cartpole-ppo", 3.8),
    ("acrobot-ppo", 29.9),
    ("mountaincar-ppo", 18.3),
    ("mountaincar-dqn", 635.5),
    ("mountaincar-dqn-paper", 715.0),
    ("dephasing-a3c-paper", 350.0),
    // Not measured: the cell above with every reward × 1 instead of × 10, the same work.
    ("dephasing-a3c-paper-scale1", 350.0),
    ("emission-a3c-paper", 350.7),
];

/// Seconds a quick expert job (its budget shortened to a few seconds) is priced at.
const QUICK_EXPERT_SECONDS: f64 = 2.0;

/// The estimate of expert job `j`: its cell's measured seconds (quick: a few seconds; a cell
/// not measured: ten minutes).
fn expert_seconds(j: &Job, e: &super::experts::ExpertJob) -> f64 {
    let cell = super::experts::cell_of(j);
    if e.sets.len() > cell.map_or(0, |c| c.sets.len()) {
        return QUICK_EXPERT_SECONDS;
    }
    EXPERT_SECONDS
        .iter()
        .find(|(name, _)| *name == j.variant.name)
        .map_or(600.0, |(_, s)| *s)
}

/// A `--set key=value` of a job, parsed.
fn set_value<T: std::str::FromStr>(job: &Job, key: &str) -> Option<T> {
    job.variant
        .sets
        .iter()
        .find_map(|s| s.strip_prefix(key)?.strip_prefix('=')?.parse().ok())
}

/// The estimated CPU seconds of `jobs` (each job's iterations × its preset's cost, plus the
/// layers it adds; an expert job its cell's measured seconds, `super::experts::CELLS`).
pub fn estimate_seconds(jobs: &[Job], configs: &Presets) -> Result<f64> {
    let mut total = 0.0;
    for j in jobs {
        if let JobKind::Expert(e) = &j.kind {
            total += expert_seconds(j, e);
            continue;
        }
        let cfg = load_preset(configs, &j.variant.preset)?;
        let iterations = set_value(j, "iterations").unwrap_or(cfg.iterations);
        let mut per = SECONDS_PER_ITERATION
            .iter()
            .find(|(p, _)| *p == j.variant.preset)
            .map_or(0.5, |(_, s)| *s);
        if let Some(l) = set_value::<usize>(j, "policy.layers") {
            if let Some((_, each, step)) = SECONDS_PER_LAYER
                .iter()
                .find(|(p, ..)| *p == j.variant.preset)
            {
                per += each * (l as f64 - cfg.policy.layers as f64);
                if cfg.policy.layers == 1 && l > 1 {
                    per += step;
                }
            }
        }
        total += per.max(0.01) * iterations as f64;
    }
    Ok(total)
}

#[cfg(test)]
mod tests {
    use super::super::variant::Variant;
    use super::*;

    fn job(preset: &str, sets: &[&str]) -> Job {
        Job {
            id: "j".into(),
            variant: Variant {
                preset: preset.into(),
                name: "v".into(),
                sets: sets.iter().map(|s| s.to_string()).collect(),
            },
            seed: 0,
            kind: JobKind::Train,
        }
    }

    #[test]
    fn known_estimates() {
        let p = Presets::BuiltIn;
        let est = |j: Job| estimate_seconds(&[j], &p).unwrap();
        // The preset: 400 iterations × 0.042 s.
        assert!((est(job("sensor_dephasing_qgail", &[])) - 16.8).abs() < 1e-9);
        // Ten layers from one: (0.042 + 9 × 0.07 + 0.05) × 400 = 288.8.
        let deep = est(job("sensor_dephasing_qgail", &["policy.layers=10"]));
        assert!((deep - 288.8).abs() < 1e-9, "{deep}");
        // Fewer layers than the preset cost less; `iterations=` scales the job.
        let shallow = est(job("cartpole_qgail", &["policy.layers=1", "iterations=6"]));
        assert!(
            (shallow - (0.033 - 2.0 * 0.006) * 6.0).abs() < 1e-9,
            "{shallow}"
        );
        // A preset without a per-layer cost ignores the depth.
        let gail = est(job("cartpole_gail", &["policy.layers=7"]));
        assert!((gail - 0.044 * 60.0).abs() < 1e-9, "{gail}");
        // An expert job costs its cell's measured seconds.
        let experts = super::super::experts::jobs(&[1000, 1001], false);
        let cells: f64 = EXPERT_SECONDS.iter().map(|(_, s)| s).sum();
        assert_eq!(EXPERT_SECONDS.len(), super::super::experts::CELLS.len());
        assert!((estimate_seconds(&experts, &p).unwrap() - 2.0 * cells).abs() < 1e-9);
    }
}
