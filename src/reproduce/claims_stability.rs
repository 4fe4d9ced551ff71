//! The paper's claims about how steady training is (sections 5.1–5.2): the spread over seeds
//! of the layer sweep's cells, return drops in the training return, stable runs on the
//! sensor, and gradients that do not vanish with depth (no barren plateau). Each reads the
//! runs of the headline and sweep cells; ids and tests are those of
//! `docs/results/claims.md`. These statistics have no interval here, so their verdicts
//! follow [`pattern`].

use std::path::Path;

use anyhow::Result;

use super::claims::{claim, interval, num, sci, Claim, Level};
use super::collect::{Results, RunResult};
use super::figures::headline_runs;
use super::figures_d::metric_columns;
use super::main_text::sweep_name;
use super::plan::{load_preset, Job, Presets, CLASSIC, SENSORS};
use super::spikes::{spikes_and_drops, SpikeStats, DROP_FRACTION, DROP_WITHIN};
use super::stats::{iqr, median};
use super::verdict::{beats, pattern, Better, TOLERANCE};

/// A run's training return per iteration from its first finished episode on, an iteration
/// that finished none holding the last value.
pub(super) fn training_return(r: &RunResult) -> Vec<f64> {
    let cols = metric_columns(r, &["train_return"]);
    let Some(col) = cols.first() else {
        return Vec::new();
    };
    let Some(first) = col.iter().position(|v| v.is_finite()) else {
        return Vec::new();
    };
    fill_forward(&col[first..])
}

/// `x` with each NaN replaced by the value before it.
fn fill_forward(x: &[f64]) -> Vec<f64> {
    let mut out = x.to_vec();
    for i in 1..out.len() {
        if !out[i].is_finite() {
            out[i] = out[i - 1];
        }
    }
    out
}

/// [`spikes_and_drops`] summed over runs, a spike being one in any of the metrics columns
/// `groups` (e.g. `grad_norm_ent_max`), aligned with [`training_return`] (iterations before
/// the first finished episode dropped; a column without data never spikes).
pub(super) fn spike_stats(runs: &[&RunResult], groups: &[&str]) -> SpikeStats {
    let mut total = SpikeStats::default();
    for r in runs {
        let ret = training_return(r);
        let grads: Vec<Vec<f64>> = metric_columns(r, groups)
            .into_iter()
            .filter(|c| c.iter().any(|v| v.is_finite()))
            .map(|c| c[c.len().saturating_sub(ret.len())..].to_vec())
            .collect();
        total.add(spikes_and_drops(&ret, &grads));
    }
    total
}

/// Return drops per run ([`spikes_and_drops`] without gradients: iterations after which the
/// training return falls, within [`DROP_WITHIN`] iterations, by more than
/// [`DROP_FRACTION`] of the run's range below its recent mean), one count per run.
pub(super) fn drops(runs: &[&RunResult]) -> Vec<f64> {
    runs.iter()
        .map(|r| spikes_and_drops(&training_return(r), &[]).calm_then_drop as f64)
        .collect()
}

/// What a drop is, for the table.
pub(super) fn drop_words() -> String {
    format!(
        "drops per run (iterations after which the training return falls by more than {DROP_FRACTION} of the run's range within {DROP_WITHIN} iterations)"
    )
}

/// Per run, the median over iterations of the metrics column `column`; then the median
/// over runs (NaN without runs or without the column).
pub(super) fn median_of(runs: &[&RunResult], column: &str) -> f64 {
    let per_run: Vec<f64> = runs
        .iter()
        .filter_map(|r| metric_columns(r, &[column]).into_iter().next())
        .map(|c| median(&c))
        .collect();
    median(&per_run)
}

/// Whether a run is stable at `level` (in the level's units, `per`): after its first
/// evaluation that meets the level, no evaluation falls below it by more than 2δ
/// (claims.md, "Thresholds"). A run that never meets the level is not stable.
fn stable(r: &RunResult, level: &Level) -> bool {
    let score = |e: &(usize, f64, f64, f64)| {
        if r.config.is_sensor() {
            e.3 / level.per
        } else {
            e.2 / level.per
        }
    };
    let delta = TOLERANCE * level.value.abs();
    let Some(first) = r.evals.iter().position(|e| score(e) >= level.value) else {
        return false;
    };
    r.evals[first..]
        .iter()
        .all(|e| score(e) >= level.value - 2.0 * delta)
}

/// Every row of this file.
pub fn rows(jobs: &[Job], res: &Results, configs: &Presets, out: &Path) -> Result<Vec<Claim>> {
    let mut c = Vec::new();
    // The sweep cells of each classic task, λ trained and fixed, by L.
    let mut spread = Vec::new();
    let mut plateau = Vec::new();
    let mut plateau_words = Vec::new();
    let mut plateau_n = usize::MAX;
    for (k, stem) in CLASSIC.iter().enumerate() {
        let preset = format!("{stem}_qgail");
        let cfg = load_preset(configs, &preset)?;
        let level = Level::of_task(&cfg, out)?;
        let env = cfg.env.as_str();
        let cell =
            |l: usize, trained: bool| res.of(jobs, &preset, &sweep_name(&cfg, &preset, l, trained));
        // C31–C33: QGAIL's training is less stable than classical GAIL's.
        let (q, g) = headline_runs(jobs, res, configs, stem)?;
        let (dq, dg) = (drops(&q), drops(&g));
        c.push(claim(
            ["C31", "C32", "C33"][k],
            "5.1",
            format!("QGAIL's training is not as stable as classical GAIL's on {env} (more return drops per run)"),
            format!("{}: QGAIL {}, GAIL {}", drop_words(), interval(&dq, 1), interval(&dg, 1)),
            beats(&dq, &dg, Better::Higher, super::verdict::Row::Faithful),
        ));
        // C17 and C21: the seed spread of the sweep cells.
        let mut iqrs = Vec::new();
        let mut smallest = usize::MAX;
        for l in 1..=5 {
            for trained in [true, false] {
                let runs = cell(l, trained);
                smallest = smallest.min(runs.len());
                if !runs.is_empty() {
                    iqrs.push(iqr(&level.of(&runs)) / level.value.abs());
                }
            }
        }
        spread.push((env.to_string(), median(&iqrs), smallest));
        if *stem == "acrobot" {
            let by_l: Vec<(usize, f64, usize)> = (1..=5)
                .map(|l| {
                    let runs = cell(l, true);
                    (l, iqr(&level.of(&runs)), runs.len())
                })
                .collect();
            let of = |l: usize| by_l[l - 1].1;
            let holds = of(2).max(of(3)) < of(1).min(of(4)).min(of(5));
            let n = by_l.iter().map(|x| x.2).min().unwrap_or(0);
            let words: Vec<String> = by_l
                .iter()
                .map(|(l, v, _)| format!("L{l} {}", num(*v, 1)))
                .collect();
            c.push(claim(
                "C21",
                "5.1, fig 3(f)",
                format!("L = 2, 3 are more stable on {env}: the seed IQR of the final return at L = 2 and L = 3 is below that at L = 1, 4 and 5 (λ trained)"),
                format!("seed IQR by L: {}", words.join(", ")),
                pattern(holds, n),
            ));
        }
        // C34: the variational gradients do not vanish with depth.
        let (g1, g5) = (
            median_of(&cell(1, true), "grad_norm_var_max"),
            median_of(&cell(5, true), "grad_norm_var_max"),
        );
        plateau_n = plateau_n.min(cell(1, true).len().min(cell(5, true).len()));
        plateau.push(g5 >= 0.1 * g1);
        plateau_words.push(format!("{env}: L = 1 {}, L = 5 {}", sci(g1), sci(g5)));
    }
    let of = |env: &str| {
        spread
            .iter()
            .find(|s| s.0 == env)
            .map_or((f64::NAN, 0), |s| (s.1, s.2))
    };
    let ((cart, nc), (mount, nm)) = (of("CartPole-v1"), of("MountainCar-v0"));
    c.push(claim(
        "C17",
        "5.1, fig 3(e)",
        "QGAIL is more unstable on MountainCar-v0 than on CartPole-v1: over the ten sweep cells, the median seed IQR of the final return over |T| is larger",
        format!("median IQR / |T|: CartPole-v1 {}, MountainCar-v0 {}", num(cart, 3), num(mount, 3)),
        pattern(mount > cart, nc.min(nm)),
    ));
    c.push(claim(
        "C34",
        "5.1",
        "QGAIL does not suffer from barren plateaus on the classic tasks: the median over iterations of the largest variational-angle gradient norm (`grad_norm_var_max`) at L = 5 is at least 0.1 × that at L = 1 (λ trained; medians over seeds)",
        plateau_words.join("; "),
        pattern(plateau.iter().all(|&p| p), if plateau_n == usize::MAX { 0 } else { plateau_n }),
    ));
    for (k, stem) in SENSORS.iter().enumerate() {
        let cfg = load_preset(configs, &format!("{stem}_qgail"))?;
        let level = Level::of_task(&cfg, out)?;
        let env = cfg.env.as_str();
        let (q, _) = headline_runs(jobs, res, configs, stem)?;
        // C62–C63: the learning process is stable.
        let steady = q.iter().filter(|r| stable(r, &level)).count();
        let never = q
            .iter()
            .filter(|r| !r.evals.iter().any(|e| e.3 / level.per >= level.value))
            .count();
        let share = steady as f64 / q.len().max(1) as f64;
        c.push(claim(
            ["C62", "C63"][k],
            "5.2",
            format!("QGAIL's learning is stable on {env}: at least 0.8 of the runs, once at the level ({}), never fall more than 2δ below it", level.words),
            format!("{steady} of {} runs stable ({share:.2}); {never} never reached the level", q.len()),
            pattern(share >= 0.8, q.len()),
        ));
        // C64–C65: no return drop.
        let d = drops(&q);
        let with = d.iter().filter(|&&x| x > 0.0).count();
        c.push(claim(
            ["C64", "C65"][k],
            "5.2",
            format!("QGAIL's training return has no drop on {env} (no drop in any run)"),
            format!(
                "{}: {}; {with} of {} runs have one",
                drop_words(),
                interval(&d, 1),
                d.len()
            ),
            pattern(with == 0, d.len()),
        ));
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_hold_the_last_value_and_a_collapse_is_a_drop() {
        assert_eq!(
            fill_forward(&[1.0, f64::NAN, f64::NAN, 4.0]),
            [1.0, 1.0, 1.0, 4.0]
        );
        // A climb to 100 that collapses to 0 at iteration 33 has drops; a steady climb none.
        let ret: Vec<f64> = (0..60)
            .map(|i| match i {
                0..20 => i as f64 * 5.0,
                20..33 => 100.0,
                _ => 0.0,
            })
            .collect();
        assert!(spikes_and_drops(&ret, &[]).calm_then_drop > 0);
        let climb: Vec<f64> = (0..60).map(f64::from).collect();
        assert_eq!(spikes_and_drops(&climb, &[]).calm_then_drop, 0);
    }
}
