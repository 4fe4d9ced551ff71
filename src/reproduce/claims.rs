//! `results.md`: one row per claim of the paper's results section — what it says, our number
//! with its 95 % confidence interval, whether it is reproduced, and the command.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;

use super::collect::{Results, RunResult};
use super::figures::param_table;
use super::plan::{load_preset, Job, Presets, CLASSIC, SENSORS};
use super::references::Grape;
use super::stats::{iqm_ci, mean, std, Estimate};

/// A verdict on a claim.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Verdict {
    Reproduced,
    Partly,
    Not,
    /// Some runs are missing.
    NoData,
}

impl Verdict {
    fn word(self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::Partly => "partly",
            Verdict::Not => "not reproduced",
            Verdict::NoData => "no data",
        }
    }
}

/// One row of `results.md`.
pub struct Claim {
    pub section: &'static str,
    pub says: String,
    pub ours: String,
    pub verdict: Verdict,
}

pub(super) fn scores(runs: &[&RunResult]) -> Vec<f64> {
    runs.iter().map(|r| r.score()).collect()
}

pub(super) fn describe(x: &[f64], digits: usize) -> String {
    if x.is_empty() {
        return "no runs".into();
    }
    let e: Estimate = iqm_ci(x, 2000, 0);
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

/// `value [lo, hi]` of an estimate over `x`, or "no runs".
fn interval(x: &[f64], e: &Estimate, digits: usize) -> String {
    if x.is_empty() {
        return "no runs".into();
    }
    format!("{:.d$} [{:.d$}, {:.d$}]", e.value, e.lo, e.hi, d = digits)
}

/// Reproduced when the IQM reaches `target`, partly when the CI's upper end does.
pub(super) fn reach(x: &[f64], target: f64) -> Verdict {
    if x.is_empty() {
        return Verdict::NoData;
    }
    let e = iqm_ci(x, 2000, 0);
    if e.value >= target {
        Verdict::Reproduced
    } else if e.hi >= target {
        Verdict::Partly
    } else {
        Verdict::Not
    }
}

/// Steps to the target per run; runs that never reached it count as their whole budget.
fn steps_to_target(runs: &[&RunResult]) -> (Vec<f64>, usize) {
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

/// Figure 5's control on `stem`: classical GAIL at QGAIL's parameter count (`matched…`) and at
/// figure 5's width (`mlp…`); `None` without those runs in the plan.
fn control_claim(
    jobs: &[Job],
    res: &Results,
    stem: &str,
    env: &str,
    target: f64,
    digits: usize,
) -> Option<Claim> {
    let gail = format!("{stem}_gail");
    let controls: Vec<(String, Vec<f64>)> = jobs
        .iter()
        .filter(|j| j.variant.preset == gail)
        .map(|j| j.variant.name.clone())
        .filter(|n| n.starts_with("matched") || n.starts_with("mlp"))
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .map(|n| {
            let x = scores(&res.of(jobs, &gail, &n));
            (n, x)
        })
        .collect();
    if controls.is_empty() {
        return None;
    }
    let solved: Vec<String> = controls
        .iter()
        .map(|(n, x)| format!("{n}: {} ({})", describe(x, digits), reach(x, target).word()))
        .collect();
    // QGAIL's parameter advantage is more than size when classical GAIL with as many policy
    // parameters (the `matched…` control) does not reach the target.
    let matched = controls.iter().find(|(n, _)| n.starts_with("matched"));
    let verdict = match matched.map(|(_, x)| reach(x, target)) {
        None | Some(Verdict::NoData) => Verdict::NoData,
        Some(Verdict::Reproduced) => Verdict::Not,
        Some(Verdict::Partly) => Verdict::Partly,
        Some(Verdict::Not) => Verdict::Reproduced,
    };
    Some(Claim {
        section: "5.2, fig 5 control",
        says: format!("QGAIL's few parameters matter on {env}: classical GAIL with as many policy parameters (one hidden layer, `matched…`) does not reach {target}; figure 5's width (`mlp…`) shown beside it"),
        ours: solved.join("; "),
        verdict,
    })
}

/// Every claim, from the runs of `jobs`.
pub fn claims(jobs: &[Job], res: &Results, configs: &Presets, out: &Path) -> Result<Vec<Claim>> {
    let mut c = Vec::new();
    for stem in CLASSIC {
        let cfg = load_preset(configs, &format!("{stem}_qgail"))?;
        for (algo, sec) in [("qgail", "5.2, fig 3(a–c)"), ("gail", "5.2, fig 3(a–c)")] {
            let runs = res.of(jobs, &format!("{stem}_{algo}"), "preset");
            let x = scores(&runs);
            let who = if algo == "qgail" {
                format!("QGAIL (L = {})", cfg.policy.layers)
            } else {
                "classical GAIL".into()
            };
            c.push(Claim {
                section: sec,
                says: format!("{who} solves {} (final return ≥ {})", cfg.env, cfg.target),
                ours: describe(&x, 1),
                verdict: reach(&x, cfg.target),
            });
        }
        let sweep = |name: &str| scores(&res.of(jobs, &format!("{stem}_qgail"), name));
        let preset = format!("{stem}_qgail");
        let name = |l: usize, trained: bool| super::plan::sweep_name(&cfg, &preset, l, trained);
        let by_layer: Vec<String> = (1..=5)
            .map(|l| (l, sweep(&name(l, true))))
            .filter(|(_, x)| !x.is_empty())
            .map(|(l, x)| format!("L{l} {:.1}", iqm_ci(&x, 2000, 0).value))
            .collect();
        let (t, f) = (
            sweep(&name(cfg.policy.layers, true)),
            sweep(&name(cfg.policy.layers, false)),
        );
        let (et, ef) = (iqm_ci(&t, 2000, 0), iqm_ci(&f, 2000, 0));
        let overlap = et.lo <= ef.hi && ef.lo <= et.hi;
        let (says, verdict) = match stem {
            "cartpole" => (
                "a single layer (L = 1) saturates CartPole; fixing λ makes no difference"
                    .to_string(),
                {
                    let l1 = sweep(&name(1, true));
                    match (reach(&l1, cfg.target), overlap) {
                        (Verdict::NoData, _) => Verdict::NoData,
                        (Verdict::Reproduced, true) => Verdict::Reproduced,
                        (Verdict::Not, false) => Verdict::Not,
                        _ => Verdict::Partly,
                    }
                },
            ),
            "mountaincar" => (
                "larger L perform better on MountainCar; fixing λ behaves poorly".to_string(),
                if t.is_empty() || f.is_empty() {
                    Verdict::NoData
                } else if ef.hi < et.lo {
                    Verdict::Reproduced
                } else {
                    Verdict::Partly
                },
            ),
            _ => (
                "L = 2, 3 are most stable on Acrobot, L = 5 is not best; fixing λ helps"
                    .to_string(),
                if t.is_empty() || f.is_empty() {
                    Verdict::NoData
                } else if ef.lo > et.hi {
                    Verdict::Reproduced
                } else {
                    Verdict::Partly
                },
            ),
        };
        c.push(Claim {
            section: "5.2, fig 3(d–f)",
            says,
            ours: format!(
                "λ trained by L (IQM): {}; at L = {}: λ trained {}, λ fixed {}",
                if by_layer.is_empty() {
                    "no runs".to_string()
                } else {
                    by_layer.join(", ")
                },
                cfg.policy.layers,
                interval(&t, &et, 1),
                interval(&f, &ef, 1),
            ),
            verdict,
        });
        if stem == "mountaincar" {
            // Convergence is a claim about Algorithm 1: a warm-started preset starts at the
            // expert's level, so its sweep cell without the warm start answers it.
            let paper = super::plan::sweep_name(
                &cfg,
                "mountaincar_qgail",
                cfg.policy.layers,
                cfg.policy.train_scaling,
            );
            let (q, qn) = steps_to_target(&res.of(jobs, "mountaincar_qgail", &paper));
            let (g, gn) = steps_to_target(&res.of(jobs, "mountaincar_gail", "preset"));
            let (eq, eg) = (iqm_ci(&q, 2000, 0), iqm_ci(&g, 2000, 0));
            c.push(Claim {
                section: "5.2, fig 3(b)",
                says: format!("QGAIL converges faster than GAIL on MountainCar (steps to {})", cfg.target),
                ours: format!(
                    "steps to target (IQM, unreached runs count as their budget): QGAIL {} ({qn}/{} reached), GAIL {} ({gn}/{} reached)",
                    interval(&q, &eq, 0), q.len(), interval(&g, &eg, 0), g.len()
                ),
                verdict: if q.is_empty() || g.is_empty() { Verdict::NoData } else if eq.hi < eg.lo { Verdict::Reproduced } else if eq.value < eg.value { Verdict::Partly } else { Verdict::Not },
            });
        }
        c.extend(control_claim(jobs, res, stem, &cfg.env, cfg.target, 1));
    }
    for stem in SENSORS {
        let cfg = load_preset(configs, &format!("{stem}_qgail"))?;
        let grape = Grape::cached(&cfg, out)?;
        for algo in ["qgail", "gail"] {
            let x: Vec<f64> = scores(&res.of(jobs, &format!("{stem}_{algo}"), "preset"))
                .iter()
                .map(|q| q / grape.qfi)
                .collect();
            let who = if algo == "qgail" {
                "QGAIL (one layer)"
            } else {
                "classical GAIL"
            };
            c.push(Claim {
                section: "5.3, fig 4",
                says: format!(
                    "{who} reaches the GRAPE optimum on {} (final QFI / GRAPE ≥ 0.98; GRAPE {:.4})",
                    cfg.env, grape.qfi
                ),
                ours: describe(&x, 4),
                verdict: reach(&x, 0.98),
            });
        }
        // As on MountainCar: the preset's cell of the paper's algorithm (its warm start off).
        let preset = format!("{stem}_qgail");
        let paper = super::plan::sensor_paper_name(&cfg, &preset);
        let (q, qn) = steps_to_target(&res.of(jobs, &preset, &paper));
        let gail = format!("{stem}_gail");
        let gail_paper = super::plan::sensor_paper_name(&load_preset(configs, &gail)?, &gail);
        let (g, gn) = steps_to_target(&res.of(jobs, &gail, &gail_paper));
        let (eq, eg) = (iqm_ci(&q, 2000, 0), iqm_ci(&g, 2000, 0));
        c.push(Claim {
            section: "5.3, fig 4",
            says: format!(
                "QGAIL converges slightly faster than GAIL on {} (steps to 0.98 × GRAPE)",
                cfg.env
            ),
            ours: format!(
                "QGAIL {} ({qn}/{} reached), GAIL {} ({gn}/{} reached)",
                interval(&q, &eq, 0),
                q.len(),
                interval(&g, &eg, 0),
                g.len()
            ),
            verdict: if q.is_empty() || g.is_empty() {
                Verdict::NoData
            } else if eq.value < eg.value {
                Verdict::Reproduced
            } else {
                Verdict::Not
            },
        });
        c.extend(control_claim(jobs, res, stem, &cfg.env, cfg.target, 3));
    }
    let params = param_table(configs)?;
    let ratio: Vec<String> = params
        .iter()
        .map(|r| {
            format!(
                "{} {} vs {} ({:.0}×)",
                r.0,
                r.2,
                r.4,
                r.4 as f64 / r.2 as f64
            )
        })
        .collect();
    c.push(Claim {
        section: "5.4, fig 5",
        says: "QGAIL needs notably fewer parameters than GAIL (L = 3, CZ, against one hidden layer of 32/64/64/128)".into(),
        ours: ratio.join("; "),
        verdict: if params.iter().all(|r| r.2 < r.4) { Verdict::Reproduced } else { Verdict::Not },
    });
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
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Reproduction of the paper's results\n");
    if quick {
        let _ = writeln!(
            s,
            "**QUICK RUN: shortened budgets and few seeds; these are not results.**\n"
        );
    }
    let _ = writeln!(s, "Command: `{command}`. Seeds: {seeds:?} (reporting seeds never choose anything; see docs/reproduce.md).");
    let _ = writeln!(s, "Numbers are each run's reported policy at its preset's fixed budget (the policy after the last iteration, or where the preset says `select`, the periodic evaluation's policy chosen on the expert data, never on the true return: {}): the interquartile mean over seeds with its 95 % bootstrap confidence interval (2000 resamples), then mean ± standard deviation.\n", selection.join(", "));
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

/// The claims' table, then the runs still missing (`what` names them).
fn table(s: &mut String, claims: &[Claim], what: &str, missing: &[String]) {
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
