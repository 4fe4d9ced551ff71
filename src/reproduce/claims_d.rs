//! The appendix-D rows of `results.md`: "a single optimizer fails" (D1), "gradient anomalies
//! in the entangling and λ groups precede return drops, and clipping removes them" (D2–D3),
//! "CQC works on the sensor, L = 10 no better than L = 4" (D4), "more layers do not help the
//! sensor" and "at T = 10 one layer reaches GRAPE" (D5), each as a number over seeds.

use std::path::Path;

use anyhow::Result;

use super::appendix::{d5_name, D2_TASKS, D5_GRID};
use super::claims::{describe, scores, Claim, Level, Verdict};
use super::collect::{Results, RunResult};
use super::figures_d::{d2_variants, variant_config};
use super::plan::{Job, Presets};
use super::references::{Grape, GRAPE_FRACTION};
use super::spikes::{SpikeStats, DROP_FRACTION, DROP_WITHIN, SPIKE_FACTOR, SPIKE_WINDOW};
use super::stats::mean;
use super::verdict::{all, beats, does_not_beat, meets, Better, Row};

/// [`super::spikes::spikes_and_drops`] over runs, in the entangling and λ groups.
fn anomaly(runs: &[&RunResult]) -> SpikeStats {
    super::claims_stability::spike_stats(runs, &["grad_norm_ent_max", "grad_norm_enc_max"])
}

/// The mean of `x` over `scale` to `digits` decimals, or "no runs".
fn ratio(x: &[f64], scale: f64, digits: usize) -> String {
    if x.is_empty() {
        return "no runs".into();
    }
    format!("{:.digits$}", mean(x) / scale)
}

/// Over the runs' `grad_steps.csv`: the minibatch steps in which some policy group's gradient
/// norm exceeds `bound`, and all steps. An element can exceed the clip only where its group's
/// norm does.
fn steps_over(runs: &[&RunResult], bound: f64) -> (usize, usize) {
    steps_over_in(runs, bound, RunResult::grad_step_max)
}

/// As [`steps_over`], with the per-step maxima `series` gives (all policy groups, or the
/// groups a norm bound applies to).
fn steps_over_in(
    runs: &[&RunResult],
    bound: f64,
    series: fn(&RunResult) -> Option<Vec<Option<f64>>>,
) -> (usize, usize) {
    let (mut over, mut all) = (0, 0);
    for steps in runs.iter().filter_map(|r| series(r)) {
        all += steps.len();
        over += steps
            .iter()
            .filter(|m| m.is_some_and(|v| v > bound))
            .count();
    }
    (over, all)
}

/// The appendix rows, from the runs of `jobs`.
pub fn claims(jobs: &[Job], res: &Results, configs: &Presets, out: &Path) -> Result<Vec<Claim>> {
    let mut c = Vec::new();
    // D1.
    let a = "acrobot_qgail";
    let level = Level::of_task(&super::plan::load_preset(configs, a)?, out)?;
    let per = scores(&res.of(jobs, a, &super::appendix::d1_per_group_name()));
    let singles: Vec<(&str, Vec<f64>)> = ["single-fixed", "single-decay"]
        .iter()
        .map(|n| (*n, scores(&res.of(jobs, a, n))))
        .collect();
    // Fails: below the per-group optimizers and short of the level, for both rates.
    let parts: Vec<Verdict> = singles
        .iter()
        .flat_map(|(_, s)| {
            [
                beats(&per, s, Better::Higher, Row::Faithful),
                meets(s, level.value, Better::Lower, Row::Faithful),
            ]
        })
        .collect();
    let mut ours = format!("per-group (preset): {}", describe(&per, 2));
    for (n, s) in &singles {
        ours.push_str(&format!("; {n}: {}", describe(s, 2)));
    }
    c.push(Claim {
        section: "C108–C109 (D, fig D1)".into(),
        says: "one Adam for every PQC group fails on Acrobot-v1, with a fixed or an exponentially decaying rate".into(),
        ours,
        verdict: all(&parts),
    });
    // D2–D3.
    for (preset, layers) in D2_TASKS {
        let no = anomaly(&res.of(jobs, preset, "zz-noclip"));
        let (p_spike, p_calm) = no.rates();
        let (over, steps) = steps_over(&res.of(jobs, preset, "zz-noclip"), 2.0);
        let mut ours = format!(
            "no clipping: {} spikes in {} iterations, P(drop after a spike) = {:.2}, P(drop otherwise) = {:.2}; {over} of {steps} minibatch steps had a policy group's gradient norm above 2 (the only steps the element-wise clip to [−2, 2] can change)",
            no.spikes, no.iterations, p_spike, p_calm
        );
        let mut clipped_drops = Vec::new();
        for (name, legend) in d2_variants(true) {
            let s = anomaly(&res.of(jobs, preset, name));
            let (ps, pc) = s.rates();
            ours.push_str(&format!(
                "; {legend}: {} spikes, P(drop after a spike) = {ps:.2}, P(drop otherwise) = {pc:.2}",
                s.spikes
            ));
            clipped_drops.push((s, pc));
        }
        // Where each bound acted: the logged norms are taken before clipping.
        let acted = |name: &str, bound: f64, bounded: bool| {
            let runs = res.of(jobs, preset, name);
            if bounded {
                steps_over_in(&runs, bound, RunResult::grad_step_max_bounded)
            } else {
                steps_over(&runs, bound)
            }
        };
        let binds: Vec<String> = [
            (
                "zz-clip2",
                2.0,
                false,
                "an element-wise clip to [−2, 2] can act (some group's norm above 2)",
            ),
            ("zz-norm3", 3.0, true, "‖g‖₂ ≤ 3 acted"),
            (
                super::appendix::D3_BINDING,
                super::appendix::D3_BINDING_NORM,
                true,
                "‖g‖₂ ≤ 0.15 acted",
            ),
        ]
        .iter()
        .map(|(n, b, bounded, what)| {
            let (o, a) = acted(n, *b, *bounded);
            let share = if a == 0 { 0.0 } else { o as f64 / a as f64 };
            format!("{n}: {what} in {o} of {a} steps ({:.1} %)", 100.0 * share)
        })
        .collect();
        ours.push_str(&format!("; where the bounds act: {}", binds.join(", ")));
        let finals: Vec<String> = [
            "zz-noclip",
            "zz-clip2",
            "zz-norm3",
            super::appendix::D3_BINDING,
        ]
        .iter()
        .map(|n| format!("{n} {}", ratio(&scores(&res.of(jobs, preset, n)), 1.0, 2)))
        .collect();
        ours.push_str(&format!(" (final returns, means: {})", finals.join(", ")));
        // A bound that never binds leaves a deterministic run bit-identical: say so.
        let base = scores(&res.of(jobs, preset, "zz-noclip"));
        let same: Vec<&str> = d2_variants(true)
            .into_iter()
            .filter(|(n, _)| !base.is_empty() && scores(&res.of(jobs, preset, n)) == base)
            .map(|(_, legend)| legend)
            .collect();
        if !same.is_empty() {
            ours.push_str(&format!("; {}: the same final return as without clipping on every seed (the bound never changed a step)", same.join(" and ")));
        }
        let precede = no.spikes >= 3 && p_spike >= 2.0 * p_calm && p_spike > 0.0;
        // Removed: with clipping no spike is followed by a drop more often than twice the base
        // rate (or no spike is followed by a drop at all).
        let removes = clipped_drops
            .iter()
            .all(|(s, pc)| s.spikes_then_drop == 0 || s.rates().0 < 2.0 * pc);
        let task = if preset.starts_with("acrobot") {
            "Acrobot-v1"
        } else {
            "MountainCar-v0"
        };
        c.push(Claim {
            section: "C111, C118–C120 (D, figs D2–D3)".into(),
            says: format!("{task} (L = {layers}, trainable ZZ): a gradient spike in θ_ent or λ precedes a return drop, and clipping removes it (spike: {SPIKE_FACTOR}× the median of the previous {SPIKE_WINDOW} iterations; drop: within {DROP_WITHIN} iterations, by {DROP_FRACTION} of the run's return range)"),
            ours,
            verdict: if no.iterations == 0 {
                Verdict::NoData
            } else {
                // Without the anomaly there is nothing for clipping to remove.
                match (precede, removes) {
                    (true, true) => Verdict::Reproduced,
                    (true, false) => Verdict::Partly,
                    (false, _) => Verdict::NotReproduced,
                }
            },
        });
    }
    // D4.
    let p = "sensor_dephasing_cqc";
    let fixed = super::appendix::d4_fixed_name();
    let grape = Grape::cached(&variant_config(configs, jobs, p, &fixed)?, out)?;
    let cqc: Vec<(&str, Vec<f64>)> = [
        ("λ fixed L = 4", fixed.as_str()),
        ("λ trained L = 4", "L4-trained"),
        ("λ trained L = 10", "L10-trained"),
    ]
    .iter()
    .map(|(l, n)| (*l, scores(&res.of(jobs, p, n))))
    .collect();
    let ours: Vec<String> = cqc
        .iter()
        .map(|(l, s)| {
            format!(
                "{l}: {} = {} × GRAPE",
                describe(s, 3),
                ratio(s, grape.qfi, 3)
            )
        })
        .collect();
    let r = |x: &[f64]| -> Vec<f64> { x.iter().map(|q| q / grape.qfi).collect() };
    let reached = all(&[
        meets(&r(&cqc[0].1), GRAPE_FRACTION, Better::Higher, Row::Faithful),
        meets(&r(&cqc[1].1), GRAPE_FRACTION, Better::Higher, Row::Faithful),
    ]);
    c.push(Claim {
        section: "C121–C122 (D, fig D4)".into(),
        says: format!("the CQC policy reaches the optimal QFI with L = 4, λ fixed and λ trained (final QFI / GRAPE ≥ {GRAPE_FRACTION})"),
        ours: ours.join("; "),
        verdict: reached,
    });
    c.push(Claim {
        section: "C125 (D, fig D4)".into(),
        says: "the CQC policy with L = 10 is worse than with L = 4 (λ trained)".into(),
        ours: format!(
            "L = 4 {}; L = 10 {}",
            describe(&r(&cqc[1].1), 3),
            describe(&r(&cqc[2].1), 3)
        ),
        verdict: beats(&r(&cqc[1].1), &r(&cqc[2].1), Better::Higher, Row::Faithful),
    });
    // D5.
    let mut deeper = Vec::new();
    let (mut helps, mut t10_parts) = (Vec::new(), Vec::new());
    let mut t10 = Vec::new();
    for (preset, layers) in D5_GRID {
        let noise = if preset.contains("dephasing") {
            "dephasing"
        } else {
            "emission"
        };
        for t in [5, 10] {
            let g = Grape::cached(
                &variant_config(configs, jobs, preset, &d5_name(preset, t, 1, true))?,
                out,
            )?;
            for trained in [false, true] {
                let base: Vec<f64> = scores(&res.of(jobs, preset, &d5_name(preset, t, 1, trained)))
                    .iter()
                    .map(|q| q / g.qfi)
                    .collect();
                let lam = if trained { "trained" } else { "fixed" };
                let mut row = format!("{noise} T = {t} λ {lam}: L = 1 {}", ratio(&base, 1.0, 3));
                for &l in &layers[1..] {
                    let s: Vec<f64> =
                        scores(&res.of(jobs, preset, &d5_name(preset, t, l, trained)))
                            .iter()
                            .map(|q| q / g.qfi)
                            .collect();
                    row.push_str(&format!(", L = {l} {}", ratio(&s, 1.0, 3)));
                    helps.push(does_not_beat(&s, &base, Better::Higher, Row::Faithful));
                }
                deeper.push(row);
                if t == 10 {
                    t10_parts.push(meets(&base, GRAPE_FRACTION, Better::Higher, Row::Faithful));
                    t10.push(format!(
                        "{noise} λ {lam}: final QFI / GRAPE {:.4}: {}",
                        g.qfi,
                        describe(&base, 3)
                    ));
                }
            }
        }
    }
    // C60–C61: fixing λ does not affect the sensor's performance (T = 5, L = 1).
    for (k, (preset, _)) in D5_GRID.iter().enumerate() {
        let g = Grape::cached(
            &variant_config(configs, jobs, preset, &d5_name(preset, 5, 1, true))?,
            out,
        )?;
        let arm = |trained: bool| -> Vec<f64> {
            scores(&res.of(jobs, preset, &d5_name(preset, 5, 1, trained)))
                .iter()
                .map(|q| q / g.qfi)
                .collect()
        };
        let (fixed, trained) = (arm(false), arm(true));
        let margin = super::verdict::TOLERANCE * GRAPE_FRACTION;
        let noise = ["dephasing", "emission"][k];
        c.push(Claim {
            section: format!("{} (5.2, fig D5)", ["C60", "C61"][k]),
            says: format!("the fixed QC architecture (λ fixed) does not affect QGAIL's performance on the {noise} sensor (T = 5, L = 1; no difference within ±{margin:.3} of final QFI / GRAPE)"),
            ours: format!(
                "final QFI / GRAPE: λ fixed {}; λ trained {}",
                describe(&fixed, 3),
                describe(&trained, 3)
            ),
            verdict: super::verdict::no_difference(&fixed, &trained, margin, Row::Faithful),
        });
    }
    c.push(Claim {
        section: "C132–C133 (D, fig D5)".into(),
        says:
            "more variational layers (L = 4, 6, 10) do not give a larger final QFI than one layer"
                .into(),
        ours: format!(
            "mean final QFI / GRAPE at the panel's T: {}",
            deeper.join("; ")
        ),
        verdict: all(&helps),
    });
    c.push(Claim {
        section: "C135, C139 (D, fig D5)".into(),
        says: "at T = 10 one layer reaches (the paper: surpasses) the GRAPE optimum; ours is the optimum of the same piecewise-constant problem, so it cannot be surpassed: we test final QFI / GRAPE ≥ 0.98".into(),
        ours: t10.join("; "),
        verdict: all(&t10_parts),
    });
    c.extend(super::claims_d_dynamics::rows(jobs, res, configs)?);
    Ok(c)
}
