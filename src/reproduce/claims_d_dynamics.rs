//! Appendix D's claims about training dynamics, from the appendix figures' runs: the
//! gradient norms of the policy's parameter groups in the unclipped runs of figure D2
//! (which group is small, whether anything vanishes, whether a θ_var spike precedes a
//! drop), and convergence against depth and λ on the sensor (figures D4–D5). Ids and tests
//! are those of `docs/results/claims.md`.

use anyhow::Result;

use super::appendix::{d4_fixed_name, d5_name, D2_TASKS, D4_PRESET, D5_GRID};
use super::claims::{describe, interval, num, sci, steps_to_target, Claim};
use super::claims_stability::{drops, median_of, spike_stats};
use super::collect::{Results, RunResult};
use super::figures_d::metric_columns;
use super::plan::Job;
use super::stats::median;
use super::verdict::{all, beats, does_not_beat, no_difference, pattern, Better, Row, Verdict};

const LOWER: Better = Better::Lower;
const F: Row = Row::Faithful;

/// The policy's parameter groups as `metrics.csv` names them (`grad_norm_<g>_max`): the
/// variational angles θ_var, the trainable entanglers θ_ent, the encoding scalings λ, the
/// output weights w.
const GROUPS: [(&str, &str); 4] = [
    ("var", "θ_var"),
    ("ent", "θ_ent"),
    ("enc", "λ"),
    ("out", "w"),
];

fn claim(section: &str, says: String, ours: String, verdict: Verdict) -> Claim {
    Claim {
        section: section.into(),
        says,
        ours,
        verdict,
    }
}

/// Each group's median over iterations and runs of its largest per-step norm.
fn group_medians(runs: &[&RunResult]) -> Vec<(&'static str, f64)> {
    GROUPS
        .iter()
        .map(|(g, name)| (*name, median_of(runs, &format!("grad_norm_{g}_max"))))
        .collect()
}

/// Per run, the median of `column` over the last tenth of its iterations divided by that
/// over the first tenth; the smallest ratio over runs (NaN without runs or data).
fn late_over_early(runs: &[&RunResult], column: &str) -> f64 {
    runs.iter()
        .filter_map(|r| metric_columns(r, &[column]).into_iter().next())
        .filter(|c| c.len() >= 10)
        .map(|c| {
            let k = c.len() / 10;
            median(&c[c.len() - k..]) / median(&c[..k])
        })
        .filter(|v| v.is_finite())
        .fold(f64::NAN, f64::min)
}

/// Every row of this file.
pub fn rows(jobs: &[Job], res: &Results, configs: &super::plan::Presets) -> Result<Vec<Claim>> {
    let mut c = Vec::new();
    let mut quantum_small = Vec::new();
    let mut quantum_words = Vec::new();
    let mut bounded = Vec::new();
    let mut bounded_words = Vec::new();
    let mut smallest = usize::MAX;
    for (k, (preset, layers)) in D2_TASKS.iter().enumerate() {
        let runs = res.of(jobs, preset, "zz-noclip");
        smallest = smallest.min(runs.len());
        let task = if preset.starts_with("acrobot") {
            "Acrobot-v1"
        } else {
            "MountainCar-v0"
        };
        let m = group_medians(&runs);
        let words: Vec<String> = m.iter().map(|(g, v)| format!("{g} {}", sci(*v))).collect();
        let at = |g: &str| m.iter().find(|x| x.0 == g).map_or(f64::NAN, |x| x.1);
        quantum_small.push(at("θ_var").max(at("θ_ent")) < at("λ").min(at("w")));
        quantum_words.push(format!("{task}: {}", words.join(", ")));
        // C112–C113: the output weights have a very small gradient norm.
        let out_least = m.iter().filter(|x| x.0 != "w").all(|x| at("w") < x.1);
        c.push(claim(
            &format!("{} (D, fig D2({}))", ["C112", "C113"][k], ["a", "c"][k]),
            format!("the output weights w have the smallest gradient norm on {task} (L = {layers}, trainable ZZ, no clip): the median of `grad_norm_out_max` is below every other group's"),
            format!("medians of each group's largest per-step norm: {}", words.join(", ")),
            pattern(out_least, runs.len()),
        ));
        // C116: no group's gradient vanishes over training.
        for (g, name) in GROUPS {
            let r = late_over_early(&runs, &format!("grad_norm_{g}_max"));
            bounded.push(r.is_nan() || r >= 0.1);
            bounded_words.push(format!("{task} {name} {}", num(r, 2)));
        }
        if task == "MountainCar-v0" {
            // C114–C115: no anomaly and no drop on MountainCar.
            let total = spike_stats(&runs, &["grad_norm_ent_max", "grad_norm_enc_max"]).spikes;
            c.push(claim(
                "C114 (D, fig D2(c–d))",
                format!("the gradient norm has no anomaly on {task} (L = {layers}, no clip): no spike in θ_ent or λ in any run"),
                format!("{total} spikes over {} runs", runs.len()),
                pattern(total == 0, runs.len()),
            ));
            let d = drops(&runs);
            let with = d.iter().filter(|&&x| x > 0.0).count();
            c.push(claim(
                "C115 (D, fig D2(c–d))",
                format!("the averaged return has no drop on {task} (L = {layers}, no clip): no drop in any run"),
                format!("drops per run {}; {with} of {} runs have one", interval(&d, 1), d.len()),
                pattern(with == 0, d.len()),
            ));
        } else {
            // C117: a θ_var spike precedes a return drop (the spike rule on θ_var).
            let total = spike_stats(&runs, &["grad_norm_var_max"]);
            let (ps, pc) = total.rates();
            let precede = total.spikes >= 3 && ps >= 2.0 * pc && ps > 0.0;
            c.push(claim(
                "C117 (D, fig D2(a–b))",
                format!("on {task} (L = {layers}, no clip) a spike in θ_var's gradient norm precedes a return drop (the spike rule of C111 on θ_var)"),
                format!("{} spikes in {} iterations, P(drop after a spike) = {ps:.2}, P(drop otherwise) = {pc:.2}", total.spikes, total.iterations),
                if total.iterations == 0 {
                    Verdict::NoData
                } else if precede {
                    pattern(true, runs.len())
                } else {
                    Verdict::NotReproduced
                },
            ));
        }
    }
    let n = if smallest == usize::MAX { 0 } else { smallest };
    c.push(claim(
        "C110 (D, fig D2)",
        "the quantum parameters have smaller gradient norms: the medians of θ_var's and θ_ent's largest per-step norms are below λ's and w's (L as in D2, trainable ZZ, no clip)".into(),
        quantum_words.join("; "),
        pattern(quantum_small.iter().all(|&x| x), n),
    ));
    c.push(claim(
        "C116 (D, fig D2)",
        "each group's gradient norm stays in a bounded range and does not vanish: its median over the last tenth of the iterations is at least 0.1 × that over the first tenth, in every run".into(),
        format!("smallest late / early ratio over runs: {}", bounded_words.join(", ")),
        pattern(bounded.iter().all(|&x| x), n),
    ));
    // Figure D4: the CQC policy's convergence against depth and λ.
    let steps = |preset: &str, name: &str| steps_to_target(&res.of(jobs, preset, name)).0;
    let (fixed4, trained4, trained10) = (
        steps(D4_PRESET, &d4_fixed_name()),
        steps(D4_PRESET, "L4-trained"),
        steps(D4_PRESET, "L10-trained"),
    );
    c.push(claim(
        "C123 (D, fig D4)",
        "more CQC layers give no advantage in convergence on the dephasing sensor: steps to 0.98 × GRAPE at L = 10 do not beat L = 4 (λ trained; an unreached run counts as its budget)".into(),
        format!("L = 4 {}; L = 10 {}", describe(&trained4, 0), describe(&trained10, 0)),
        does_not_beat(&trained10, &trained4, LOWER, F),
    ));
    let cqc = super::plan::load_preset(configs, D4_PRESET)?;
    let budget = (cqc.iterations * cqc.steps_per_iter) as f64;
    let margin = super::verdict::TOLERANCE * budget;
    c.push(claim(
        "C126 (D, fig D4)",
        format!("fixing λ does not affect the CQC policy's convergence at L = 4: steps to 0.98 × GRAPE, no difference within ±{margin:.0} steps (5 % of the budget)"),
        format!("λ fixed {}; λ trained {}", describe(&fixed4, 0), describe(&trained4, 0)),
        no_difference(&fixed4, &trained4, margin, F),
    ));
    // Figure D5: the QC policy's convergence against depth (T = 5, λ fixed and trained).
    for (k, (preset, layers)) in D5_GRID.iter().enumerate() {
        let noise = if k == 0 { "dephasing" } else { "emission" };
        let mut parts = Vec::new();
        let mut words = Vec::new();
        for trained in [false, true] {
            let one = steps(preset, &d5_name(preset, 5, 1, trained));
            words.push(format!(
                "λ {} L = 1 {}",
                if trained { "trained" } else { "fixed" },
                interval(&one, 0)
            ));
            for &l in &layers[1..] {
                let deeper = steps(preset, &d5_name(preset, 5, l, trained));
                words.push(format!("L = {l} {}", interval(&deeper, 0)));
                parts.push(does_not_beat(&deeper, &one, LOWER, F));
            }
        }
        let ls: Vec<String> = layers[1..].iter().map(|l| l.to_string()).collect();
        c.push(claim(
            &format!("{} (D, fig D5)", ["C130", "C131"][k]),
            format!("more layers do not accelerate training on the {noise} sensor (T = 5): steps to 0.98 × GRAPE at L = {} do not beat L = 1, λ fixed and trained", ls.join(", ")),
            words.join("; "),
            all(&parts),
        ));
    }
    let (dephasing, _) = D5_GRID[0];
    let mut parts = Vec::new();
    for shallow in [1, 4] {
        for deep in [6, 10] {
            parts.push(beats(
                &steps(dephasing, &d5_name(dephasing, 5, shallow, false)),
                &steps(dephasing, &d5_name(dephasing, 5, deep, false)),
                LOWER,
                F,
            ));
        }
    }
    let w: Vec<String> = [1, 4, 6, 10]
        .iter()
        .map(|&l| {
            format!(
                "L = {l} {}",
                interval(&steps(dephasing, &d5_name(dephasing, 5, l, false)), 0)
            )
        })
        .collect();
    c.push(claim(
        "C134 (D, fig D5(d–g))",
        "at L = 6 and 10 the dephasing sensor converges even slower than at L = 1 and 4: each of L = 1, 4 beats each of L = 6, 10 in steps to 0.98 × GRAPE (T = 5, λ fixed)".into(),
        w.join(", "),
        all(&parts),
    ));
    // C136: no barren plateau at depth on the sensor.
    let g = |l: usize| {
        median_of(
            &res.of(jobs, dephasing, &d5_name(dephasing, 5, l, false)),
            "grad_norm_var_max",
        )
    };
    let (g1, g10) = (g(1), g(10));
    let n = res
        .of(jobs, dephasing, &d5_name(dephasing, 5, 10, false))
        .len();
    c.push(claim(
        "C136 (D, fig D5)",
        "larger layers show no barren plateau on the dephasing sensor: the median `grad_norm_var_max` at L = 10 is at least 0.1 × that at L = 1 (T = 5, λ fixed)".into(),
        format!("L = 1 {}, L = 10 {}", sci(g1), sci(g10)),
        pattern(g10 >= 0.1 * g1, n),
    ));
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_groups_are_the_metrics_columns_of_the_policy() {
        // The columns `metrics.csv` writes for a QC policy with trainable entanglers.
        let names: Vec<String> = GROUPS
            .iter()
            .map(|(g, _)| format!("grad_norm_{g}_max"))
            .collect();
        assert_eq!(
            names,
            [
                "grad_norm_var_max",
                "grad_norm_ent_max",
                "grad_norm_enc_max",
                "grad_norm_out_max"
            ]
        );
        assert!(late_over_early(&[], "grad_norm_var_max").is_nan());
    }
}
