//! Table B1's environment specifications (C90–C92, C94, C96–C97), each read from the
//! task itself and from one episode of a constant action, its optimal returns (C93, C95)
//! against the experts' mean returns, and appendix C's counts of the state–action pairs
//! the runs imitate (C98–C101).

use anyhow::{bail, Result};

use super::{check, claim, within, REL};
use crate::reproduce::claims::Claim;
use crate::reproduce::collect::Results;
use crate::reproduce::plan::{load_preset, Presets};
use crate::reproduce::verdict::Verdict;
use qgail_core::envs::{Action, Space};
use qgail_core::gail::config::GailConfig;

/// What one episode of `env` with a constant action showed: its length, how it ended, every
/// reward, and the first observation component at each step.
struct Episode {
    len: usize,
    truncated: bool,
    rewards: Vec<f64>,
    first: Vec<f64>,
}

fn episode(env: &str, action: Action) -> Result<Episode> {
    let mut e = qgail_core::tasks::make(env)?;
    let mut ep = Episode {
        len: 0,
        truncated: false,
        rewards: Vec::new(),
        first: vec![e.reset(Some(0))?[0]],
    };
    loop {
        let s = e.step(&action)?;
        ep.len += 1;
        ep.rewards.push(s.reward);
        ep.first.push(s.observation[0]);
        if s.terminated || s.truncated {
            ep.truncated = s.truncated && !s.terminated;
            return Ok(ep);
        }
        if ep.len > 100_000 {
            bail!("{env}: an episode of more than 100 000 steps");
        }
    }
}

/// `(observation dimension, actions or controls, discrete)` of `env`.
fn spaces(env: &str) -> Result<(usize, usize, bool)> {
    let t = qgail_core::tasks::task(env)?;
    let a = t.action_space();
    Ok((t.obs_dim(), a.dim(), matches!(a, Space::Discrete { .. })))
}

/// C90–C92, C94, C96–C97: table B1's environment specifications.
pub(super) fn rows(c: &mut Vec<Claim>) -> Result<()> {
    let all = |r: &[f64], v: f64| r.iter().all(|x| *x == v);
    // CartPole: +1 per step until termination; the maximum is the horizon times that.
    let (o, a, d) = spaces("CartPole-v1")?;
    let h = qgail_core::tasks::time_limit("CartPole-v1").unwrap_or(0);
    let ep = episode("CartPole-v1", Action::Discrete(0))?;
    c.push(claim(
        "C90",
        "B1",
        "CartPole-v1: observation 4, Discrete 2, horizon 500, reward +1 until termination, maximum 500.0",
        format!("observation {o}, {} {a}, horizon {h}; an episode of action 0: {} steps, every reward +1: {}, so a maximum of {h}", if d { "Discrete" } else { "continuous" }, ep.len, all(&ep.rewards, 1.0)),
        check(o == 4 && a == 2 && d && h == 500 && all(&ep.rewards, 1.0)),
    ));
    // MountainCar: the horizon, and the reward against the height sin(3x).
    let (o, a, d) = spaces("MountainCar-v0")?;
    let h = qgail_core::tasks::time_limit("MountainCar-v0").unwrap_or(0);
    let ep = episode("MountainCar-v0", Action::Discrete(0))?;
    c.push(claim(
        "C91",
        "B1",
        "MountainCar-v0: observation 2, Discrete 3, horizon 200",
        format!(
            "observation {o}, {} {a}, horizon {h} (an episode of action 0 truncated at {})",
            if d { "Discrete" } else { "continuous" },
            ep.len
        ),
        check(o == 2 && a == 3 && d && h == 200 && ep.len == 200 && ep.truncated),
    ));
    let heights: Vec<f64> = ep.first.iter().map(|x| (3.0 * x).sin()).collect();
    let (lo, hi) = heights
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(*v), h.max(*v))
        });
    let flat = all(&ep.rewards, -1.0);
    c.push(claim(
        "C92",
        "B1",
        "MountainCar-v0's reward is −1 + height until termination",
        format!("MountainCar-v0 (Gymnasium's) gives {} at each of {} steps while the height sin(3x) ran over [{lo:.3}, {hi:.3}]: no height term", if flat { "−1" } else { "rewards other than −1" }, ep.len),
        check(!flat && hi > lo),
    ));
    let (o, a, d) = spaces("Acrobot-v1")?;
    let h = qgail_core::tasks::time_limit("Acrobot-v1").unwrap_or(0);
    let ep = episode("Acrobot-v1", Action::Discrete(1))?;
    c.push(claim(
        "C94",
        "B1",
        "Acrobot-v1: observation 6, Discrete 3, horizon 500, reward −1 until termination",
        format!("observation {o}, {} {a}, horizon {h}; an episode of action 1: {} steps, every reward −1: {}", if d { "Discrete" } else { "continuous" }, ep.len, all(&ep.rewards, -1.0)),
        check(o == 6 && a == 3 && d && h == 500 && all(&ep.rewards, -1.0)),
    ));
    for (id, env) in ["C96", "C97"].iter().zip(qgail_core::sensor::ENV_IDS) {
        let (o, a, d) = spaces(env)?;
        let ep = episode(env, Action::Continuous(vec![0.0; a]))?;
        c.push(claim(
            id,
            "B1, B",
            format!("{env}: observation 8 (the density matrix's elements), continuous, p = 3 Pauli controls, horizon T/Δt = 50"),
            format!("observation {o}, {} {a}, an episode of {} steps", if d { "Discrete" } else { "continuous" }, ep.len),
            check(o == 8 && a == 3 && !d && ep.len == 50),
        ));
    }
    Ok(())
}

/// C93, C95: table B1's "Opt. re." is the best attainable mean return, so no expert of the
/// task's presets beats it (its demonstrations' mean return, recorded in the evidence; by
/// more than 1 % of it). No data without an expert.
pub(super) fn optima(c: &mut Vec<Claim>, configs: &Presets, res: &Results) -> Result<()> {
    for (id, stem, opt) in [("C93", "mountaincar", -110.0), ("C95", "acrobot", -81.12)] {
        let mut levels = Vec::new();
        for algo in ["qgail", "gail"] {
            let cfg = load_preset(configs, &format!("{stem}_{algo}"))?;
            if let Some(l) = res.expert_level(&cfg) {
                levels.push((format!("{stem}_{algo}"), l));
            }
        }
        let env = load_preset(configs, &format!("{stem}_qgail"))?.env;
        let ours = levels
            .iter()
            .map(|(p, l)| format!("{p} {l:.2}"))
            .collect::<Vec<_>>()
            .join(", ");
        let beaten = levels.iter().any(|(_, l)| *l > opt + REL * f64::abs(opt));
        c.push(claim(
            id,
            "B1",
            format!("{env}'s optimal return is {opt}: no expert's mean return beats it"),
            if levels.is_empty() {
                "no expert file".into()
            } else {
                format!("the experts' mean returns: {ours}")
            },
            if levels.is_empty() {
                Verdict::NoData
            } else {
                check(!beaten)
            },
        ));
    }
    Ok(())
}

/// One count of C98–C101: the pairs a run of `cfg` imitates against `says`, or `None`
/// without its expert file.
fn pair_count(res: &Results, cfg: &GailConfig, says: usize) -> Option<(String, bool)> {
    let n = res.expert_pairs(cfg)?;
    let name = crate::reproduce::sidecar::expert_key(cfg);
    Some((
        format!("{name} ({} episodes) {n}", cfg.expert_episodes),
        within(n as f64, says as f64),
    ))
}

/// The claim row of the counts `found` (no data when there is none).
fn pair_row(id: &str, says: String, found: &[(String, bool)]) -> Claim {
    claim(
        id,
        "C",
        says,
        if found.is_empty() {
            "no expert file".into()
        } else {
            format!(
                "pairs: {}",
                found
                    .iter()
                    .map(|f| f.0.as_str())
                    .collect::<Vec<_>>()
                    .join("; ")
            )
        },
        if found.is_empty() {
            Verdict::NoData
        } else {
            check(found.iter().all(|f| f.1))
        },
    )
}

/// C98–C101, appendix C's counts of the state–action pairs the runs imitate: 50 000 for
/// CartPole, 20 000 for MountainCar and 50 000 for Acrobot (both presets of each task), and
/// 100 T/Δt for a sensor, for each sensor preset and each sensor expert a run of `res`
/// imitates (the T = 10 cells). A count, so no interval: reproduced within [`REL`] of the
/// paper's number, contradicted otherwise (recorded in the evidence).
pub(super) fn pairs(c: &mut Vec<Claim>, configs: &Presets, res: &Results) -> Result<()> {
    for (id, stem, says) in [
        ("C98", "cartpole", 50_000),
        ("C99", "mountaincar", 20_000),
        ("C100", "acrobot", 50_000),
    ] {
        let mut found = Vec::new();
        let mut env = String::new();
        for algo in ["qgail", "gail"] {
            let cfg = load_preset(configs, &format!("{stem}_{algo}"))?;
            env.clone_from(&cfg.env);
            found.extend(
                pair_count(res, &cfg, says).map(|(f, ok)| (format!("{stem}_{algo}: {f}"), ok)),
            );
        }
        c.push(pair_row(
            id,
            format!("the expert data of {env} holds {says} state–action pairs"),
            &found,
        ));
    }
    // The sensors: every preset, then every other sensor expert the runs imitate.
    let mut cfgs = Vec::new();
    for stem in crate::reproduce::presets::SENSORS {
        for algo in ["qgail", "gail"] {
            cfgs.push(load_preset(configs, &format!("{stem}_{algo}"))?);
        }
    }
    cfgs.extend(
        res.runs
            .values()
            .filter(|r| r.config.is_sensor())
            .map(|r| r.config.clone()),
    );
    let mut seen = std::collections::BTreeSet::new();
    let mut found = Vec::new();
    for cfg in cfgs {
        if !seen.insert(crate::reproduce::sidecar::pairs_key(&cfg)) {
            continue;
        }
        let horizon = sensor_horizon(&cfg.env)?;
        found.extend(
            pair_count(res, &cfg, 100 * horizon)
                .map(|(f, ok)| (format!("{}, T/Δt = {horizon}: {f}", cfg.env), ok)),
        );
    }
    c.push(pair_row(
        "C101",
        "a sensor's expert data holds 100 T/Δt state–action pairs (5 000 at T = 5, 10 000 at T = 10)".into(),
        &found,
    ));
    Ok(())
}

/// The steps of a sensor episode, T/Δt: one episode of zero controls.
fn sensor_horizon(env: &str) -> Result<usize> {
    let (_, a, _) = spaces(env)?;
    Ok(episode(env, Action::Continuous(vec![0.0; a]))?.len)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_specification_rows_are_decided_without_runs() {
        let mut c = Vec::new();
        rows(&mut c).unwrap();
        let ids: Vec<&str> = c
            .iter()
            .map(|r| r.section.split(' ').next().unwrap())
            .collect();
        assert_eq!(ids, ["C90", "C91", "C92", "C94", "C96", "C97"]);
        assert_eq!(c[0].verdict, Verdict::Reproduced, "{}", c[0].ours);
        assert_eq!(c[4].verdict, Verdict::Reproduced, "{}", c[4].ours);
    }

    #[test]
    fn an_expert_that_beats_the_optimal_return_contradicts_it() {
        let configs = Presets::BuiltIn;
        let key =
            |p: &str| crate::reproduce::sidecar::expert_key(&load_preset(&configs, p).unwrap());
        let verdicts = |mc: f64| {
            let mut m = std::collections::BTreeMap::new();
            m.insert(key("mountaincar_qgail"), mc);
            let res = Results {
                recorded_experts: Some(m),
                ..Results::default()
            };
            let mut c = Vec::new();
            optima(&mut c, &configs, &res).unwrap();
            (c[0].verdict, c[1].verdict)
        };
        assert_eq!(verdicts(-120.0), (Verdict::Reproduced, Verdict::NoData));
        assert_eq!(verdicts(-110.5), (Verdict::Reproduced, Verdict::NoData));
        assert_eq!(verdicts(-105.0).0, Verdict::Contradicted);
    }

    #[test]
    fn the_pair_counts_are_exact_and_read_from_the_record() {
        let configs = Presets::BuiltIn;
        let key =
            |p: &str| crate::reproduce::sidecar::pairs_key(&load_preset(&configs, p).unwrap());
        let mut m = std::collections::BTreeMap::new();
        m.insert(key("cartpole_qgail"), 50_000);
        m.insert(key("mountaincar_qgail"), 11_000);
        m.insert(key("sensor_dephasing_qgail"), 5_000);
        let res = Results {
            recorded_expert_pairs: Some(m),
            ..Results::default()
        };
        let mut c = Vec::new();
        pairs(&mut c, &configs, &res).unwrap();
        let ids: Vec<&str> = c
            .iter()
            .map(|r| r.section.split(' ').next().unwrap())
            .collect();
        assert_eq!(ids, ["C98", "C99", "C100", "C101"]);
        // Both CartPole presets imitate the same file, so one count decides the row.
        assert_eq!(c[0].verdict, Verdict::Reproduced, "{}", c[0].ours);
        assert_eq!(c[1].verdict, Verdict::Contradicted, "{}", c[1].ours);
        assert_eq!(c[2].verdict, Verdict::NoData);
        assert!(c[3].ours.contains("T/Δt = 50"), "{}", c[3].ours);
        assert_eq!(c[3].verdict, Verdict::Reproduced, "{}", c[3].ours);
    }
}
