//! `results.md`: one row per claim — what the paper says (or, in the rows marked "ours",
//! what our improvement on the paper's algorithm says), our number with its 95 %
//! confidence interval, and the verdict of the one rule in [`super::verdict`].
//! The rows themselves: [`super::claims_main`] (the paper's claims, each on the paper's
//! Algorithm 1), [`super::claims_refs`] (the paper's claims that reference computations
//! decide, with no runs) and [`super::claims_ours`] (our improvements, each beside its
//! baseline).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;

use super::collect::{Results, RunResult};
use super::plan::{load_preset, Job, Presets, CLASSIC, SENSORS};
use super::references::{solved, Grape, GRAPE_FRACTION};
use super::stats::{iqm_ci, mean, std};
pub use super::verdict::Verdict;
use super::verdict::{MIN_RUNS, RESAMPLES};
use qgail_core::gail::config::GailConfig;

/// One row of `results.md`.
pub struct Claim {
    /// The claim's id in docs/results/claims.md and the paper's section, e.g. `C1 (4, fig 3(a))`.
    pub section: String,
    pub says: String,
    pub ours: String,
    pub verdict: Verdict,
}

/// The row of claim `id` (claims.md) at the paper's place `where_` (`C1 (4, fig 3(a))`).
pub(super) fn claim(
    id: &str,
    where_: &str,
    says: impl Into<String>,
    ours: String,
    verdict: Verdict,
) -> Claim {
    Claim {
        section: format!("{id} ({where_})"),
        says: says.into(),
        ours,
        verdict,
    }
}

pub(super) fn scores(runs: &[&RunResult]) -> Vec<f64> {
    runs.iter().map(|r| r.score()).collect()
}

/// The score of a run's last policy (its reported one where it reports the last).
pub(super) fn last_score(r: &RunResult) -> f64 {
    match &r.summary.last_policy {
        Some(p) if r.config.is_sensor() => p.final_qfi.unwrap_or(f64::NAN),
        Some(p) => p.mean_return,
        None => r.score(),
    }
}

/// `IQM v [lo, hi], mean m ± s (n = k)`; below [`MIN_RUNS`] runs without the interval.
pub(super) fn describe(x: &[f64], digits: usize) -> String {
    if x.is_empty() {
        return "no runs".into();
    }
    let e = iqm_ci(x, RESAMPLES, 0);
    if x.len() < MIN_RUNS {
        return format!(
            "IQM {:.d$}, mean {:.d$} ± {:.d$} (n = {}, too few runs for an interval)",
            e.value,
            mean(x),
            std(x),
            x.len(),
            d = digits
        );
    }
    format!(
        "IQM {:.d$} [{:.d$}, {:.d$}], mean {:.d$} ± {:.d$} (n = {})",
        e.value,
        e.lo,
        e.hi,
        mean(x),
        std(x),
        x.len(),
        d = digits
    )
}

/// `value [lo, hi]` of the IQM over `x` (without the interval below [`MIN_RUNS`] runs), or
/// "no runs".
pub(super) fn interval(x: &[f64], digits: usize) -> String {
    if x.is_empty() {
        return "no runs".into();
    }
    let e = iqm_ci(x, RESAMPLES, 0);
    if x.len() < MIN_RUNS {
        return format!("{:.d$} (n = {})", e.value, x.len(), d = digits);
    }
    format!("{:.d$} [{:.d$}, {:.d$}]", e.value, e.lo, e.hi, d = digits)
}

/// `v` to `digits` decimals, or "no runs" for NaN (a statistic of no runs).
pub(super) fn num(v: f64, digits: usize) -> String {
    if v.is_nan() {
        "no runs".into()
    } else {
        format!("{v:.digits$}")
    }
}

/// `v` in scientific notation with three decimals, or "no runs" for NaN.
pub(super) fn sci(v: f64) -> String {
    if v.is_nan() {
        "no runs".into()
    } else {
        format!("{v:.3e}")
    }
}

/// Steps to the target per run; runs that never reached it count as their whole budget.
pub(super) fn steps_to_target(runs: &[&RunResult]) -> (Vec<f64>, usize) {
    let reached = runs
        .iter()
        .filter(|r| r.summary.steps_to_target.is_some())
        .count();
    let v = runs
        .iter()
        .map(|r| r.summary.steps_to_target.unwrap_or(r.summary.env_steps) as f64)
        .collect();
    (v, reached)
}

/// A task's level of success: Gymnasium's `reward_threshold` on the classic tasks (final
/// return), [`GRAPE_FRACTION`] of the GRAPE optimum on the sensor (final QFI over GRAPE's).
pub(super) struct Level {
    /// The level, in the units of [`Level::of`].
    pub value: f64,
    /// What reaching it means, for the table.
    pub words: String,
    /// Digits of the scores in the table.
    pub digits: usize,
    /// Scores are divided by this (GRAPE's QFI on the sensor, else 1).
    pub per: f64,
}

impl Level {
    /// The level of `cfg`'s task (GRAPE cached in `out`).
    pub fn of_task(cfg: &GailConfig, out: &Path) -> Result<Self> {
        if let Some((threshold, optimum)) = solved(&cfg.env) {
            return Ok(Self {
                value: threshold,
                words: format!("final return ≥ {threshold}, Gymnasium's reward_threshold; table B1's optimum {optimum}"),
                digits: 1,
                per: 1.0,
            });
        }
        let grape = Grape::cached(cfg, out)?;
        Ok(Self {
            value: GRAPE_FRACTION,
            words: format!(
                "final QFI / GRAPE ≥ {GRAPE_FRACTION}; GRAPE {:.4}",
                grape.qfi
            ),
            digits: 4,
            per: grape.qfi,
        })
    }

    /// The runs' scores in the level's units.
    pub fn of(&self, runs: &[&RunResult]) -> Vec<f64> {
        scores(runs).iter().map(|s| s / self.per).collect()
    }
}

/// Every claim, from the runs of `jobs`: the paper's, then ours.
pub fn claims(jobs: &[Job], res: &Results, configs: &Presets, out: &Path) -> Result<Vec<Claim>> {
    let mut c = super::claims_main::rows(jobs, res, configs, out)?;
    c.extend(super::claims_stability::rows(jobs, res, configs, out)?);
    c.extend(super::claims_ablations::rows(jobs, res, configs, out)?);
    c.extend(super::claims_depth::rows(jobs, res, configs, out)?);
    c.extend(super::claims_refs::rows(configs, out, res)?);
    c.extend(super::claims_ours::rows(jobs, res, configs, out)?);
    Ok(c)
}

/// Each preset's reported policy, as `name: select` (for `results.md`'s header).
pub fn selection(configs: &Presets) -> Result<Vec<String>> {
    let mut out = Vec::new();
    for stem in CLASSIC.iter().chain(SENSORS.iter()) {
        for algo in ["qgail", "gail"] {
            let name = format!("{stem}_{algo}");
            let cfg = load_preset(configs, &name)?;
            let how = serde_json::to_value(cfg.select)?;
            out.push(format!("`{name}` {}", how.as_str().unwrap_or("?")));
        }
    }
    Ok(out)
}

/// `results.md` from the claims, with the command, the seeds, each preset's reported policy
/// and what is missing.
pub fn markdown(
    claims: &[Claim],
    command: &str,
    seeds: &[u64],
    missing: &[String],
    quick: bool,
    selection: &[String],
    frozen: Option<&super::manifest::Manifest>,
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Reproduction of the paper's results\n");
    if quick {
        let _ = writeln!(
            s,
            "**QUICK RUN: shortened budgets and few seeds; these are not results.**\n"
        );
    }
    let _ = writeln!(s, "Command: `{command}`. Seeds: {seeds:?}.\n");
    match frozen {
        Some(m) => {
            let _ = writeln!(s, "{}", m.markdown());
        }
        None if !quick => {
            let _ = writeln!(
                s,
                "**Frozen on**: no study manifest (`manifest.json`) beside these runs.\n"
            );
        }
        None => {}
    }
    let _ = writeln!(s, "**Protocol** (docs/reproduce.md, written before the run): the presets were frozen before these seeds were first trained, and each run was trained once at its preset's fixed budget; tuning used seeds 0–99 only. The paper's claims are judged on the paper's Algorithm 1 as the paper describes it (no warm start, the last policy, the paper's experts: PPO/DQN on the classic tasks, A3C+PPO on the sensor); the rows marked \"ours\" are our improvements, each beside the headline row of its task. \"Solves\" means Gymnasium's `reward_threshold`; on the sensor, a final QFI of at least {GRAPE_FRACTION} × GRAPE's. Each row gives the interquartile mean (IQM) over seeds with its 95 % bootstrap confidence interval ({RESAMPLES} resamples; no interval under {MIN_RUNS} runs), then mean ± standard deviation. The presets' reported policies: {}.\n", selection.join(", "));
    let _ = writeln!(s, "**Verdicts**, one rule for every row (docs/results/claims.md, \"Verdicts\"; `src/reproduce/verdict.rs`), with the tolerance δ = {:.0} % of the threshold's magnitude: a threshold T is *reproduced* when the IQM meets T and the interval's far end lies within δ of it, *partly reproduced* when the IQM meets T but the interval reaches further, *not reproduced* when the IQM misses T but the interval still reaches it, *contradicted* when the whole interval misses T. \"A beats B\" reads the bootstrap interval of d = IQM(A) − IQM(B) (each arm resampled from its own runs): reproduced when it lies above 0, partly when only d > 0, not reproduced when d ≤ 0 but the interval includes 0, contradicted when it lies below 0; \"no difference\" is reproduced when that interval lies inside ±δ and contradicted when it lies outside; \"does not beat\" is the negation of \"beats\". Under {MIN_RUNS} runs a row is at most partly reproduced and never contradicted. The rows that reference computations decide (GRAPE optima, environment specifications, parameter counts, presets; no runs) are deterministic checks: reproduced when the computed value satisfies the claim (floats within 1 %), contradicted when it does not.\n", super::verdict::TOLERANCE * 100.0);
    table(&mut s, claims, "runs", missing);
    s
}

/// The appendix-D section of `results.md`: its table and the appendix runs still missing.
pub fn appendix_markdown(claims: &[Claim], seeds: &[u64], missing: &[String]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\n## Appendix D\n");
    let _ = writeln!(s, "Figures D1–D5 (`qgail reproduce appendix`), seeds {seeds:?} for the appendix's own variants (the presets they share with figures 3–4 use the seeds above); the same protocol: fixed budgets, the preset's reported policy.\n");
    table(&mut s, claims, "appendix runs", missing);
    s
}

/// The study's measured cost: `runs` runs that took `seconds` of wall time at one thread each.
pub fn cost_markdown(runs: usize, seconds: f64) -> String {
    format!(
        "\n**Cost**, measured: {runs} runs, {:.2} CPU hours (the sum of the runs' own wall times, each at one thread; the experts' recordings not included).\n",
        seconds / 3600.0
    )
}

/// The claims' table, then the runs still missing (`what` names them).
pub(super) fn table(s: &mut String, claims: &[Claim], what: &str, missing: &[String]) {
    let _ = writeln!(s, "| section | the paper says | ours | verdict |");
    let _ = writeln!(s, "|---|---|---|---|");
    for c in claims {
        let verdict = c.verdict.word();
        let _ = writeln!(s, "| {} | {} | {} | {verdict} |", c.section, c.says, c.ours);
    }
    if !missing.is_empty() {
        let _ = writeln!(
            s,
            "\nMissing {what} ({}): {}",
            missing.len(),
            missing.join(", ")
        );
    }
}
