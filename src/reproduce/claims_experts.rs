//! `results.md`'s "The experts": the paper's claims about its experts (section 5.1,
//! appendices C and E), from the expert jobs of `qgail reproduce experts`
//! ([`super::experts`]): each cell's recorded mean return (or final QFI over GRAPE's) per
//! seed, against Gymnasium's threshold or 0.98 × GRAPE, the A3C+PPO expert with and without
//! eq 33's amplification of the reward, and over the A3C+PPO trainings the rank correlation
//! of evaluation return and final QFI.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use super::claims::{describe, Claim};
use super::experts::{self, ExpertCell, CELLS};
use super::plan::{load_preset, Presets};
use super::references::{solved, Grape, GRAPE_FRACTION};
use super::verdict::{all, beats, meets, pattern, Better, Row};

/// One seed's recorded expert.
struct Recorded {
    summary: serde_json::Value,
    dir: PathBuf,
}

/// The cell named `name`.
fn cell(name: &str) -> &'static ExpertCell {
    CELLS
        .iter()
        .find(|c| c.name == name)
        .expect("a cell of CELLS")
}

/// The recorded experts of `cell` on `seeds` under `roots` (`runs/<id>/` or `<id>/`), and
/// the ids with none.
fn recorded(cell: &ExpertCell, seeds: &[u64], roots: &[PathBuf]) -> (Vec<Recorded>, Vec<String>) {
    let (mut found, mut missing) = (Vec::new(), Vec::new());
    for &seed in seeds {
        let id = experts::job_id(cell, seed);
        let hit = roots
            .iter()
            .flat_map(|r| [r.join("runs").join(&id), r.join(&id)])
            .find_map(|dir| Some((experts::read_summary(&dir)?, dir)));
        match hit {
            Some((summary, dir)) => found.push(Recorded { summary, dir }),
            None => missing.push(id),
        }
    }
    (found, missing)
}

fn field(r: &Recorded, key: &str) -> f64 {
    r.summary
        .get(key)
        .and_then(|v| v.as_f64())
        .unwrap_or(f64::NAN)
}

/// Spearman's rank correlation of `a` and `b` (ties share their mean rank); `None` under 3
/// pairs or where one side is constant.
pub fn spearman(a: &[f64], b: &[f64]) -> Option<f64> {
    fn ranks(x: &[f64]) -> Vec<f64> {
        let mut idx: Vec<usize> = (0..x.len()).collect();
        idx.sort_by(|&i, &j| x[i].total_cmp(&x[j]));
        let mut r = vec![0.0; x.len()];
        let mut i = 0;
        while i < idx.len() {
            let mut j = i;
            while j + 1 < idx.len() && x[idx[j + 1]] == x[idx[i]] {
                j += 1;
            }
            for &k in &idx[i..=j] {
                r[k] = (i + j) as f64 / 2.0;
            }
            i = j + 1;
        }
        r
    }
    if a.len() != b.len() || a.len() < 3 {
        return None;
    }
    let (ra, rb) = (ranks(a), ranks(b));
    let m = (a.len() - 1) as f64 / 2.0;
    let cov: f64 = ra.iter().zip(&rb).map(|(x, y)| (x - m) * (y - m)).sum();
    let va: f64 = ra.iter().map(|x| (x - m).powi(2)).sum();
    let vb: f64 = rb.iter().map(|y| (y - m).powi(2)).sum();
    (va > 0.0 && vb > 0.0).then(|| cov / (va * vb).sqrt())
}

/// The evaluations of an A3C+PPO training (`expert.metrics.csv`): `(eval_return,
/// eval_final_qfi)` of every evaluated iteration.
fn evaluations(dir: &Path) -> Result<Vec<(f64, f64)>> {
    let path = dir.join("expert.metrics.csv");
    let mut rd =
        csv::Reader::from_path(&path).with_context(|| format!("cannot read {}", path.display()))?;
    let head = rd.headers()?.clone();
    let col = |name: &str| {
        head.iter()
            .position(|h| h == name)
            .with_context(|| format!("{}: no column `{name}`", path.display()))
    };
    let (r, q) = (col("eval_return")?, col("eval_final_qfi")?);
    let mut out = Vec::new();
    for row in rd.records() {
        let row = row?;
        let num = |i: usize| row.get(i).and_then(|s| s.parse::<f64>().ok());
        if let (Some(a), Some(b)) = (num(r), num(q)) {
            if a.is_finite() && b.is_finite() {
                out.push((a, b));
            }
        }
    }
    Ok(out)
}

/// Each recorded sensor expert's mean final QFI over GRAPE's.
fn qfi_fractions(found: &[Recorded], grape: &Grape) -> Vec<f64> {
    found
        .iter()
        .map(|r| field(r, "mean_final_qfi") / grape.qfi)
        .collect()
}

/// The level rows: each classic cell's mean return against its threshold.
fn return_rows(seeds: &[u64], roots: &[PathBuf], missing: &mut Vec<String>) -> Vec<Claim> {
    let rows: [(&str, &str, &str, f64, Better, &str); 5] = [
        ("C6 (5.1)", "cartpole-ppo", "\"using the PPO optimized classical policy … for Acrobot-v1 and CartPole-v1\": the CartPole-v1 PPO expert", 475.0, Better::Higher, "reaches 475"),
        ("C7 (5.1)", "acrobot-ppo", "same words: the Acrobot-v1 PPO expert", -100.0, Better::Higher, "reaches −100"),
        ("C8 (5.1)", "mountaincar-ppo", "\"PPO is not suitable for training the MountainCar-v0 for its extreme reward sparsity\": PPO (CartPole settings) at the DQN expert's 120 000 steps", -110.0, Better::Lower, "stays at or below −110"),
        ("C9 (5.1, A.1)", "mountaincar-dqn", "\"The DQN algorithm is highly suited for sparse reward environments such as MountainCar\": the DQN expert (rl-baselines3-zoo settings)", -110.0, Better::Higher, "reaches −110"),
        ("C105 (C, E)", "mountaincar-dqn-paper", "\"the expert trajectories of MountainCar-v0 are collected via the training DQN algorithm\": table D1's DQN (`preset=paper`)", -110.0, Better::Higher, "reaches −110"),
    ];
    let mut out = Vec::new();
    for (section, name, says, t, way, words) in rows {
        let c = cell(name);
        let (found, lost) = recorded(c, seeds, roots);
        missing.extend(lost);
        let x: Vec<f64> = found.iter().map(|r| field(r, "mean_return")).collect();
        let optimum = solved(c.env).map_or(String::new(), |(_, o)| {
            format!(" (Gymnasium's reward_threshold; table B1's optimum {o})")
        });
        out.push(Claim {
            section: section.into(),
            says: says.into(),
            ours: format!(
                "mean return of 100 recorded episodes {}; {words}{optimum}",
                describe(&x, 1)
            ),
            verdict: meets(&x, t, way, Row::Faithful),
        });
    }
    out
}

/// The A3C+PPO rows: table D1's expert reaches 0.98 × GRAPE (C106, C107), beats itself
/// without eq 33's × 10 (C4), and over its training a larger evaluation return goes with a
/// larger final QFI (C5).
fn sensor_rows(
    seeds: &[u64],
    roots: &[PathBuf],
    configs: &Presets,
    out: &Path,
    missing: &mut Vec<String>,
) -> Result<Vec<Claim>> {
    let mut rows = Vec::new();
    let (mut rhos, mut best_agrees, mut runs) = (Vec::new(), 0usize, 0usize);
    let mut amplified = Vec::new();
    for (section, name, stem) in [
        ("C106 (C)", "dephasing-a3c-paper", "sensor_dephasing"),
        ("C107 (C)", "emission-a3c-paper", "sensor_emission"),
    ] {
        let cfg = load_preset(configs, &format!("{stem}_qgail"))?;
        let grape = Grape::cached(&cfg, out)?;
        let (found, lost) = recorded(cell(name), seeds, roots);
        missing.extend(lost);
        let x = qfi_fractions(&found, &grape);
        rows.push(Claim {
            section: section.into(),
            says: format!("\"we adopt the A3C+PPO algorithm to produce the optimal quantum control sequences\": {}, table D1's A3C+PPO (`preset=paper`, C = 10)", cfg.env),
            ours: format!("final QFI / GRAPE {} (GRAPE {:.4}); reaches {GRAPE_FRACTION}", describe(&x, 4), grape.qfi),
            verdict: meets(&x, GRAPE_FRACTION, Better::Higher, Row::Faithful),
        });
        if name == "dephasing-a3c-paper" {
            amplified.clone_from(&x);
        }
        for r in &found {
            let ev = evaluations(&r.dir)?;
            let (ret, qfi): (Vec<f64>, Vec<f64>) = ev.iter().copied().unzip();
            if let Some(rho) = spearman(&ret, &qfi) {
                rhos.push(rho);
                let best = |v: &[f64]| (0..v.len()).max_by(|&i, &j| v[i].total_cmp(&v[j]));
                let top = qfi.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                runs += 1;
                best_agrees += usize::from(best(&ret).is_some_and(|i| qfi[i] >= top));
            }
        }
    }
    // C4: the same expert with eq 33's amplification undone (every reward × 1).
    let cfg = load_preset(configs, "sensor_dephasing_qgail")?;
    let grape = Grape::cached(&cfg, out)?;
    let (found, lost) = recorded(cell("dephasing-a3c-paper-scale1"), seeds, roots);
    missing.extend(lost);
    let plain = qfi_fractions(&found, &grape);
    rows.push(Claim {
        section: "C4 (4, eq 33)".into(),
        says: "\"we amplify the reward with 10 times so that the gradient norm … is also amplified …, which is beneficial for the training process\": table D1's A3C+PPO on sensor-dephasing with every step's reward × 10 (eq 33, C106's cell) against × 1 (`--env-set reward_scale=1`)".into(),
        ours: format!(
            "final QFI / GRAPE × 10 {}, × 1 {}; × 10 beats × 1",
            describe(&amplified, 4),
            describe(&plain, 4)
        ),
        verdict: beats(&amplified, &plain, Better::Higher, Row::Faithful),
    });
    let holds = runs > 0 && 2 * best_agrees >= runs;
    rows.push(Claim {
        section: "C5 (4, eq 33)".into(),
        says: "\"Intuitively, maximizing the cumulated reward value can lead to a larger QFI\": over each A3C+PPO training (C106–C107's runs), evaluation return against final QFI".into(),
        ours: format!(
            "Spearman ρ per run {}; > 0. The best-return evaluation has the best final QFI in {best_agrees} of {runs} runs (at least half)",
            describe(&rhos, 3)
        ),
        verdict: all(&[
            meets(&rhos, 0.0, Better::Higher, Row::Faithful),
            pattern(holds, runs),
        ]),
    });
    Ok(rows)
}

/// Every row of "The experts", and the expert jobs with no record under `roots`.
pub fn claims(
    seeds: &[u64],
    roots: &[PathBuf],
    configs: &Presets,
    out: &Path,
) -> Result<(Vec<Claim>, Vec<String>)> {
    let mut missing = Vec::new();
    let mut rows = return_rows(seeds, roots, &mut missing);
    rows.extend(sensor_rows(seeds, roots, configs, out, &mut missing)?);
    Ok((rows, missing))
}

/// The section of `results.md`: the experts' manifest (where the study has one), its table
/// and the expert jobs still missing.
pub fn markdown(
    claims: &[Claim],
    seeds: &[u64],
    missing: &[String],
    frozen: Option<&super::manifest::Manifest>,
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "\n## The experts\n");
    if let Some(m) = frozen {
        let _ = writeln!(
            s,
            "{}",
            m.markdown_of("Experts trained on", "cells (command hashes)")
        );
    }
    let _ = writeln!(s, "The experts themselves (`qgail reproduce experts`: one `qgail expert` per cell and seed, seeds {seeds:?}), each judged on the mean return of its 100 recorded deterministic episodes, or on the sensor its final QFI over GRAPE's.\n");
    super::claims::table(&mut s, claims, "expert jobs", missing);
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reproduce::verdict::Verdict;

    #[test]
    fn spearman_of_orders_and_ties() {
        assert_eq!(spearman(&[1.0, 2.0, 3.0], &[10.0, 20.0, 30.0]), Some(1.0));
        assert_eq!(spearman(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]), Some(-1.0));
        assert_eq!(spearman(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]), None);
        let r = spearman(&[1.0, 2.0, 2.0, 4.0], &[1.0, 3.0, 2.0, 4.0]).unwrap();
        assert!(r > 0.9 && r < 1.0, "{r}");
    }

    #[test]
    fn rows_read_fabricated_experts() {
        let dir = tempfile::tempdir().unwrap();
        let seeds: Vec<u64> = (0..5).collect();
        for s in &seeds {
            let run = dir
                .path()
                .join("runs")
                .join(experts::job_id(cell("cartpole-ppo"), *s));
            std::fs::create_dir_all(&run).unwrap();
            let summary = format!("{{\"mean_return\": {}}}", 498.0 + *s as f64);
            std::fs::write(experts::summary_path(&run), summary).unwrap();
        }
        let mut missing = Vec::new();
        let rows = return_rows(&seeds, &[dir.path().to_path_buf()], &mut missing);
        assert!(rows[0].section.starts_with("C6"));
        assert_eq!(rows[0].verdict, Verdict::Reproduced, "{}", rows[0].ours);
        assert_eq!(rows[1].verdict, Verdict::NoData);
        // Every cell but CartPole's is missing on every seed.
        assert_eq!(missing.len(), 4 * seeds.len());
        let text = markdown(&rows, &seeds, &missing, None);
        assert!(text.starts_with("\n## The experts\n"), "{text}");
        assert!(text.contains("| C6 (5.1) |"), "{text}");
    }

    #[test]
    fn evaluations_skip_iterations_without_one() {
        let dir = tempfile::tempdir().unwrap();
        let csv = "iteration,eval_return,eval_final_qfi\n1,NaN,NaN\n2,3.5,14.0\n3,4.0,15.0\n";
        std::fs::write(dir.path().join("expert.metrics.csv"), csv).unwrap();
        assert_eq!(evaluations(dir.path()).unwrap(), [(3.5, 14.0), (4.0, 15.0)]);
    }
}
