//! The rows of our improvements on the paper's algorithm, each a claim of its own beside the
//! headline row it improves on (the same task and algorithm): behaviour cloning alone, the
//! warm start followed by Algorithm 1, GRAPE's demonstrations on the sensor instead of the
//! paper's A3C+PPO ones, each preset as shipped (its departures together), and each
//! preset's policy-selection rule against the last policy of the same runs.

use std::path::Path;

use anyhow::Result;

use super::claims::{describe, interval, last_score, Claim, Level};
use super::collect::Results;
use super::main_text::improvements;
use super::plan::{load_preset, Job, Presets, CLASSIC, SENSORS};
use super::variant::{departures, Departure};
use super::verdict::{beats, meets, Better, Row};
use qgail_core::gail::config::{Algo, GailConfig};

/// The name under which the plan trains `name` of `preset`: `name`, or `preset` where that
/// variant left the preset unchanged ([`super::plan::variants`]).
fn planned<'a>(jobs: &[Job], preset: &str, name: &'a str) -> &'a str {
    if jobs
        .iter()
        .any(|j| j.variant.preset == preset && j.variant.name == name)
    {
        name
    } else {
        "preset"
    }
}

/// What an improvement cell of `cfg` is, in words.
fn label(cfg: &GailConfig, preset: &str, name: &str) -> String {
    let (algo, policy) = match cfg.algo {
        Algo::Qgail => ("QGAIL", "VQC"),
        Algo::Gail => ("classical GAIL", "MLP"),
    };
    let epochs = super::variant::bc_sets(preset)
        .first()
        .cloned()
        .unwrap_or_default();
    match name {
        "bc-only" => format!(
            "behaviour cloning alone ({policy} policy, `{epochs}`, no iteration of Algorithm 1)"
        ),
        "bc" => format!("behaviour cloning (`{epochs}`), then {algo} (Algorithm 1)"),
        "grape-expert" => {
            format!("{algo} (Algorithm 1) on GRAPE's demonstrations instead of A3C+PPO's")
        }
        _ => {
            let d: Vec<&str> = departures(preset).iter().map(|d| d.words()).collect();
            format!("the `{preset}` preset as shipped ({})", d.join(", "))
        }
    }
}

/// Every row of our improvements.
pub fn rows(jobs: &[Job], res: &Results, configs: &Presets, out: &Path) -> Result<Vec<Claim>> {
    let mut c = Vec::new();
    for stem in CLASSIC.iter().chain(SENSORS.iter()) {
        for preset in [format!("{stem}_qgail"), format!("{stem}_gail")] {
            let cfg = load_preset(configs, &preset)?;
            let level = Level::of_task(&cfg, out)?;
            let section = if cfg.is_sensor() {
                "ours, beside C49–C50"
            } else {
                "ours, beside C1–C3"
            };
            let what = if cfg.is_sensor() {
                "reaches the GRAPE optimum on"
            } else {
                "solves"
            };
            let mut seen = Vec::new();
            for v in improvements(&cfg, &preset) {
                let name = planned(jobs, &preset, &v.name).to_string();
                // A preset that departs from nothing is its own headline row.
                if seen.contains(&name) || (name == "preset" && departures(&preset).is_empty()) {
                    continue;
                }
                seen.push(name.clone());
                let name = name.as_str();
                let in_plan = jobs
                    .iter()
                    .any(|j| j.variant.preset == preset && j.variant.name == name);
                if !in_plan {
                    continue;
                }
                let x = level.of(&res.of(jobs, &preset, name));
                let words = if name == v.name {
                    label(&cfg, &preset, name)
                } else {
                    format!("{} (= the preset)", label(&cfg, &preset, &v.name))
                };
                c.push(Claim {
                    section: section.into(),
                    says: format!("{words} {what} {} ({})", cfg.env, level.words),
                    ours: describe(&x, level.digits),
                    verdict: meets(&x, level.value, Better::Higher, Row::Faithful),
                });
            }
            if departures(&preset).contains(&Departure::Selection) {
                let runs = res.of(jobs, &preset, "preset");
                let reported = level.of(&runs);
                let last: Vec<f64> = runs.iter().map(|r| last_score(r) / level.per).collect();
                let rule = serde_json::to_value(cfg.select)?;
                c.push(Claim {
                    section: section.into(),
                    says: format!(
                        "`{preset}`: the policy its rule `select = {}` reports scores above the last policy of the same runs",
                        rule.as_str().unwrap_or("?")
                    ),
                    ours: format!(
                        "reported {}, last {} (IQM)",
                        interval(&reported, level.digits),
                        interval(&last, level.digits)
                    ),
                    verdict: beats(&reported, &last, Better::Higher, Row::Faithful),
                });
            }
        }
    }
    Ok(c)
}
