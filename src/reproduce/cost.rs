//! What a study costs: seconds per iteration of each preset on the machine the project is
//! developed on, and the estimate `qgail reproduce --plan` prints.

use anyhow::Result;

use super::plan::{load_preset, Job, Presets};

/// Seconds per iteration of each preset at one thread on the 2-core machine this project
/// is developed on, two jobs at a time (as `--jobs 2` runs them). Measured in two steps: the
/// median of five tuning-seed runs of the code before the vectorised activations and fused
/// layers (`wall_seconds / iterations` in their `summary.json`, two `xargs -P 2` workers,
/// periodic evaluation included), divided by that preset's speed-up measured side by side
/// with `scripts/bench-presets.py` (old and new binaries alternated on seeds 0–4; the table in
/// `docs/results/speed.md`). A variant's own layers and widths are not modelled.
const SECONDS_PER_ITERATION: [(&str, f64); 11] = [
    ("cartpole_qgail", 0.102 / 2.82),
    ("cartpole_gail", 0.186 / 3.28),
    ("mountaincar_qgail", 0.197 / 3.34),
    ("mountaincar_gail", 0.265 / 4.62),
    ("acrobot_qgail", 0.139 / 3.23),
    ("acrobot_gail", 0.214 / 4.35),
    ("sensor_dephasing_qgail", 0.111 / 2.56),
    ("sensor_dephasing_gail", 0.126 / 3.68),
    ("sensor_emission_qgail", 0.111 / 2.69),
    ("sensor_emission_gail", 0.135 / 4.17),
    // Not from the tuning runs: 60 iterations of seed 0 beside two study jobs, divided by
    // sensor_dephasing_qgail's speed-up (its circuit and networks are the same kind).
    ("sensor_dephasing_cqc", 0.21 / 2.56),
];

/// Extra seconds per iteration for each variational layer a variant adds to its preset's
/// (the circuit's cost, which the vectorised activations and fused layers did not change)
/// (`policy.layers=`), on 8 qubits (the sensor) and on fewer (the classic tasks): one sensor
/// iteration took 0.107 s at L = 1 and 0.555 s at L = 10 (`qgail train --config
/// configs/sensor_dephasing_qgail.toml --set policy.layers=10 --set iterations=6`).
const SECONDS_PER_LAYER: [f64; 2] = [0.05, 0.01];

/// A `--set key=value` of a job, parsed.
fn set_value<T: std::str::FromStr>(job: &Job, key: &str) -> Option<T> {
    job.variant
        .sets
        .iter()
        .find_map(|s| s.strip_prefix(key)?.strip_prefix('=')?.parse().ok())
}

/// The estimated CPU seconds of `jobs` (each job's iterations × its preset's cost, plus the
/// layers it adds).
pub fn estimate_seconds(jobs: &[Job], configs: &Presets) -> Result<f64> {
    let mut total = 0.0;
    for j in jobs {
        let cfg = load_preset(configs, &j.variant.preset)?;
        let iterations = set_value(j, "iterations").unwrap_or(cfg.iterations);
        let mut per = SECONDS_PER_ITERATION
            .iter()
            .find(|(p, _)| *p == j.variant.preset)
            .map_or(0.5, |(_, s)| *s);
        if let Some(l) = set_value::<usize>(j, "policy.layers") {
            let each = SECONDS_PER_LAYER[usize::from(!cfg.is_sensor())];
            per += each * (l as f64 - cfg.policy.layers as f64);
        }
        total += per.max(0.01) * iterations as f64;
    }
    Ok(total)
}
