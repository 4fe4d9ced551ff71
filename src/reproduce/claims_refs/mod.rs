//! The paper's claims that reference computations decide: GRAPE optima, environment
//! specifications, parameter counts, expert settings. They need no training run, have no
//! seeds, and follow the deterministic-check rule of docs/results/claims.md ("Verdicts"):
//! reproduced when the computed value satisfies the claim (floats within 1 %), contradicted
//! when it does not. GRAPE results are cached in the study folder (`grape_refs-*.json`,
//! carried by the evidence like the figures' GRAPE optima); table B1's environment
//! specifications and optimal returns are [`specs`].

mod specs;

use std::path::Path;

use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

use super::claims::{claim, Claim};
use super::collect::Results;
use super::figures::param_table;
use super::plan::{load_preset, Presets, CLASSIC, SENSORS};
use super::references::{cached_json, Grape};
use super::verdict::Verdict;
use qgail_core::gail::config::GailConfig;
use qgail_core::sensor::mp::{classical_fisher, Measurement};
use qgail_core::sensor::{AllPaulis, ControlTask, GrapeOptions, Noise, SensorConfig};

/// The relative tolerance of a float in a deterministic check.
const REL: f64 = 0.01;

/// The noiseless limit of eq 36 at the paper's T = 5: T².
const T_SQUARED: f64 = 25.0;

/// The deterministic-check verdict: reproduced when the claim holds, else contradicted.
fn check(ok: bool) -> Verdict {
    if ok {
        Verdict::Reproduced
    } else {
        Verdict::Contradicted
    }
}

/// `x` equals `target` within [`REL`] of `|target|`.
fn within(x: f64, target: f64) -> bool {
    (x - target).abs() <= REL * target.abs()
}

/// `x ≥ t`, short by at most [`REL`] of `|t|`.
fn at_least(x: f64, t: f64) -> bool {
    x >= t - REL * t.abs()
}

/// `x < t` beyond float tolerance: below `t` by more than [`REL`] of `|t|`.
fn clearly_below(x: f64, t: f64) -> bool {
    x < t - REL * t.abs()
}

/// Every row of this file, in the order of docs/results/claims.md.
/// `res` gives the experts' levels (C93, C95) and the pairs the runs imitate (C98–C101).
pub fn rows(configs: &Presets, out: &Path, res: &Results) -> Result<Vec<Claim>> {
    let mut c = Vec::new();
    grape_rows(&mut c, configs, out)?;
    param_rows(&mut c, configs)?;
    specs::rows(&mut c)?;
    specs::optima(&mut c, configs, res)?;
    specs::pairs(&mut c, configs, res)?;
    let eps: Vec<String> = CLASSIC
        .iter()
        .flat_map(|s| [format!("{s}_qgail"), format!("{s}_gail")])
        .map(|p| Ok(format!("{p} {}", load_preset(configs, &p)?.expert_episodes)))
        .collect::<Result<_>>()?;
    c.push(claim(
        "C104",
        "C, 5.1",
        "we generate 100 trajectories for three classic environments (the presets' `expert_episodes`)",
        format!("expert_episodes: {}", eps.join(", ")),
        check(eps.iter().all(|e| e.ends_with(" 100"))),
    ));
    Ok(c)
}

/// The one-qubit task of a sensor preset (the multi-qubit sensor at n = 1 is it, number
/// for number).
fn sensor_of(cfg: &GailConfig) -> Result<SensorConfig> {
    let m = qgail_core::sensor::default_config(&cfg.env)?;
    if m.qubits != 1 {
        bail!("{}: not the paper's one-qubit sensor", cfg.env);
    }
    Ok(m.base)
}

/// One probe state's GRAPE optimum (C41).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct ProbeQfi {
    bloch: [f64; 3],
    qfi: f64,
}

/// The pure probe states of C41's grid other than |+⟩: the other five Pauli eigenstates and
/// the eight states `(±1, ±1, ±1)/√3`.
fn probe_grid() -> Vec<[f64; 3]> {
    let mut g = vec![
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    let r = 1.0 / 3f64.sqrt();
    for sx in [1.0, -1.0] {
        for sy in [1.0, -1.0] {
            for sz in [1.0, -1.0] {
                g.push([sx * r, sy * r, sz * r]);
            }
        }
    }
    g
}

/// C41–C47, C53, C138: the GRAPE optima of section 5.2 and appendix D.
fn grape_rows(c: &mut Vec<Claim>, configs: &Presets, out: &Path) -> Result<()> {
    let mut plus_best = Vec::new();
    let mut fisher = Vec::new();
    let (mut probes_ok, mut fisher_ok) = (true, true);
    let mut optima = Vec::new();
    for stem in SENSORS {
        let cfg = load_preset(configs, &format!("{stem}_qgail"))?;
        let g = Grape::cached(&cfg, out)?;
        let base = sensor_of(&cfg)?;
        // C41: GRAPE from each other pure probe state of the grid.
        let grid: Vec<ProbeQfi> = cached_json(out, &format!("refs-probes-{}", cfg.env), || {
            probe_grid()
                .into_iter()
                .map(|bloch| {
                    let task = SensorConfig {
                        probe_bloch: bloch,
                        ..base.clone()
                    };
                    let r = qgail_core::sensor::grape(&task, &GrapeOptions::default())?;
                    Ok::<_, anyhow::Error>(ProbeQfi { bloch, qfi: r.qfi })
                })
                .collect()
        })?;
        let best = grid
            .iter()
            .max_by(|a, b| a.qfi.total_cmp(&b.qfi))
            .expect("a non-empty grid");
        probes_ok &= at_least(g.qfi, best.qfi);
        plus_best.push(format!(
            "{}: \\|+⟩ {:.4}, best other {:.4} at r = ({:.3}, {:.3}, {:.3})",
            cfg.env, g.qfi, best.qfi, best.bloch[0], best.bloch[1], best.bloch[2]
        ));
        // C42: the X-basis measurement's classical Fisher information on GRAPE's final state.
        let sensor = qgail_core::sensor::make_env(&cfg.env)?.sensor().clone();
        let flat = qgail_core::sensor::flatten(&g.controls, sensor.n_controls())?;
        let fin = sensor.dynamics()?.final_state(&flat, sensor.steps()?)?;
        let cfi = classical_fisher(&fin.rho, &[fin.drho], &Measurement::X.effects(1))[(0, 0)];
        fisher_ok &= within(cfi, g.qfi);
        fisher.push(format!(
            "{}: X-basis CFI {cfi:.4}, QFI {:.4}",
            cfg.env, g.qfi
        ));
        optima.push((cfg, g, base));
    }
    c.push(claim(
        "C41",
        "5.2",
        "the optimal probe state is (\\|0⟩ + \\|1⟩)/√2: GRAPE's final QFI from \\|+⟩ is at least that from the other probe states (the five other Pauli eigenstates and the eight (±1, ±1, ±1)/√3, T = 5)",
        plus_best.join("; "),
        check(probes_ok),
    ));
    c.push(claim(
        "C42",
        "5.2",
        "the optimal measurement (the X basis) obtains the largest QFI given the optimal control: its classical Fisher information on GRAPE's final state equals the QFI (within 1 %), each noise",
        format!(
            "{} (GRAPE maximises the QFI alone; controls that would also turn the final state towards the X basis are not searched here)",
            fisher.join("; ")
        ),
        check(fisher_ok),
    ));
    // C43: the noiseless sensor (dephasing rate η = 0).
    let (deph, _, deph_base) = &optima[0];
    let free = Grape::cached_task(out, &format!("refs-noiseless-{}", deph.env), || {
        let mut task = deph_base.clone();
        if let Noise::Dephasing { eta, .. } = &mut task.noise {
            *eta = 0.0;
        }
        Ok(task)
    })?;
    c.push(claim(
        "C43",
        "5.2, eq 36",
        "the largest QFI is T² (= 25 at T = 5): GRAPE's optimum on the noiseless sensor (η = 0)",
        format!("{:.4} (no control {:.4})", free.qfi, free.no_control_qfi),
        check(within(free.qfi, T_SQUARED)),
    ));
    let emis = &optima[1];
    for (id, (cfg, g, _)) in ["C44", "C45"].iter().zip([&optima[0], emis]) {
        c.push(claim(
            id,
            "5.2",
            format!("with {} noise the largest QFI (T² = 25) cannot be obtained even with the optimal control: GRAPE's optimum is below 25", cfg.env),
            format!("GRAPE {:.4}", g.qfi),
            check(clearly_below(g.qfi, T_SQUARED)),
        ));
    }
    for (id, (cfg, g, _)) in ["C46", "C47"].iter().zip([&optima[0], emis]) {
        c.push(claim(
            id,
            "5.2",
            format!("on {} optimal control shows a QFI enhancement over no control: GRAPE's optimum is above the no-control QFI", cfg.env),
            format!("GRAPE {:.4}, no control {:.4}", g.qfi, g.no_control_qfi),
            check(clearly_below(g.no_control_qfi, g.qfi)),
        ));
    }
    // C53: a third control, σ3, on emission.
    let three = Grape::cached_task(out, &format!("refs-sigma3-{}", emis.0.env), || {
        Ok(AllPaulis::new(emis.2.clone())?)
    })?;
    c.push(claim(
        "C53",
        "5.2, figure 4(d)",
        "under spontaneous emission it is not necessary to apply the Pauli-Z control: GRAPE with σ3 added reaches no more than the two-control optimum (+1 %)",
        format!("σ1 σ2 σ3: {:.4}, σ1 σ2: {:.4}", three.qfi, emis.1.qfi),
        check(three.qfi <= emis.1.qfi * (1.0 + REL)),
    ));
    // C138: the gap at T = 10 against T = 5 (the T = 10 optimum is figure D5's).
    let mut ten = emis.0.clone();
    ten.env = format!("{}-T10", emis.0.env);
    let g10 = Grape::cached(&ten, out)?;
    let (gap5, gap10) = (
        emis.1.qfi - emis.1.no_control_qfi,
        g10.qfi - g10.no_control_qfi,
    );
    c.push(claim(
        "C138",
        "D",
        "at longer evolution times the gap between the control-enhanced QFI and the QFI without control is amplified (emission: GRAPE − no control at T = 10 against T = 5)",
        format!(
            "T = 10: {:.4} − {:.4} = {gap10:.4}; T = 5: {:.4} − {:.4} = {gap5:.4}",
            g10.qfi, g10.no_control_qfi, emis.1.qfi, emis.1.no_control_qfi
        ),
        check(gap10 > gap5),
    ));
    Ok(())
}

/// The policy parameters of `preset` with `sets` applied.
fn params(configs: &Presets, preset: &str, sets: &[&str]) -> Result<usize> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let cfg = configs.load(preset, &sets)?;
    let task = qgail_core::tasks::task(&cfg.env)?;
    let p = qgail_core::gail::build::build_policy(
        &cfg,
        task.obs_dim(),
        &task.action_space(),
        &mut qgail_core::rng::rng(0),
        &candle_core::Device::Cpu,
    )?;
    Ok(p.num_params())
}

/// Least-squares slope and R² of `y` against `x`.
fn linear_fit(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let syy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
    let slope = sxy / sxx;
    let r2 = if syy == 0.0 {
        1.0
    } else {
        sxy * sxy / (sxx * syy)
    };
    (slope, r2)
}

/// C58–C59, C69, C71: parameter counts (section 5.2, table 1, figure 5).
fn param_rows(c: &mut Vec<Claim>, configs: &Presets) -> Result<()> {
    for (id, stem) in ["C58", "C59"].iter().zip(SENSORS) {
        let (q, g) = (format!("{stem}_qgail"), format!("{stem}_gail"));
        let one = params(configs, &q, &["policy.layers=1"])?;
        let gail = params(configs, &g, &[])?;
        let d1 = params(configs, &g, &["policy.hidden=[200,200,200]"])?;
        let env = load_preset(configs, &q)?.env;
        c.push(claim(
            id,
            "5.2",
            format!("QGAIL with a single variational layer has significantly fewer parameters than the classical algorithm on {env}: at least 10× fewer than the GAIL preset and than table D1's 3 × 200 MLP"),
            format!(
                "QGAIL (L = 1) {one}; GAIL preset {gail} ({:.1}×), 3 × 200 MLP {d1} ({:.1}×)",
                gail as f64 / one as f64,
                d1 as f64 / one as f64
            ),
            check(at_least(gail as f64, 10.0 * one as f64) && at_least(d1 as f64, 10.0 * one as f64)),
        ));
    }
    let rows: Vec<_> = param_table(configs)?
        .into_iter()
        .filter(|r| qgail_core::tasks::task(&r.0).is_ok_and(|t| !t.is_sensor()))
        .collect();
    let n: Vec<f64> = rows.iter().map(|r| r.1 as f64).collect();
    let pts = |col: fn(&(String, usize, usize, usize, usize)) -> usize| -> String {
        rows.iter()
            .map(|r| format!("n = {}: {}", r.1, col(r)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let ln = |v: &[f64]| -> Vec<f64> { v.iter().map(|x| x.ln()).collect() };
    let gail: Vec<f64> = rows.iter().map(|r| r.4 as f64).collect();
    let (slope, _) = linear_fit(&ln(&n), &ln(&gail));
    c.push(claim(
        "C69",
        "T1, 5.2",
        "in GAIL the parameter complexity scales as O(n²): the log–log slope of GAIL's parameter count (figure 5's one hidden layer) against the observation dimension n of the classic tasks is at least 1.5",
        format!("{} parameters: slope {slope:.3}", pts(|r| r.4)),
        check(at_least(slope, 1.5)),
    ));
    let cz: Vec<f64> = rows.iter().map(|r| r.2 as f64).collect();
    let (slope, r2) = linear_fit(&n, &cz);
    c.push(claim(
        "C71",
        "T1, 5.2",
        "for QGAIL on classical data the complexity scales as O(n), a linear increment: QGAIL's parameter count (L = 3, CZ) against n of the classic tasks fits a line with R² ≥ 0.95",
        format!("{} parameters: slope {slope:.2} per dimension, R² {r2:.4}", pts(|r| r.2)),
        check(at_least(r2, 0.95)),
    ));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_check_rule_and_its_tolerance() {
        assert_eq!(check(true), Verdict::Reproduced);
        assert_eq!(check(false), Verdict::Contradicted);
        assert!(within(24.8, 25.0) && !within(24.7, 25.0));
        assert!(at_least(1.49, 1.5) && !at_least(1.48, 1.5));
        assert!(clearly_below(24.7, 25.0) && !clearly_below(24.8, 25.0));
    }

    #[test]
    fn a_line_fits_exactly_and_a_square_has_slope_two() {
        let (s, r2) = linear_fit(&[2.0, 4.0, 6.0], &[5.0, 9.0, 13.0]);
        assert!((s - 2.0).abs() < 1e-12 && (r2 - 1.0).abs() < 1e-12);
        let x = [2f64, 4.0, 6.0];
        let y: Vec<f64> = x.iter().map(|v| (3.0 * v * v).ln()).collect();
        let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
        assert!((linear_fit(&lx, &y).0 - 2.0).abs() < 1e-12);
    }

    #[test]
    fn the_probe_grid_is_pure_and_leaves_out_plus() {
        let g = probe_grid();
        assert_eq!(g.len(), 13);
        for r in &g {
            let n: f64 = r.iter().map(|v| v * v).sum();
            assert!((n - 1.0).abs() < 1e-12);
            assert_ne!(*r, [1.0, 0.0, 0.0]);
        }
    }

    /// Every row, from GRAPE computed once into the study folder, then read back from its
    /// caches: the same rows, no row undecided.
    #[test]
    fn every_row_is_decided_and_redrawn_from_its_caches() {
        let dir = tempfile::tempdir().unwrap();
        let res = Results {
            recorded_experts: Some(Default::default()),
            recorded_expert_pairs: Some(Default::default()),
            ..Results::default()
        };
        let a = rows(&Presets::BuiltIn, dir.path(), &res).unwrap();
        let caches = std::fs::read_dir(dir.path())
            .unwrap()
            .filter(|e| {
                let n = e
                    .as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .to_string();
                n.starts_with("grape_refs-") && n.ends_with(".json")
            })
            .count();
        assert_eq!(caches, 4);
        let b = rows(&Presets::BuiltIn, dir.path(), &res).unwrap();
        assert_eq!(a.len(), 26);
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(
                (&x.section, &x.ours, x.verdict),
                (&y.section, &y.ours, y.verdict)
            );
            // Without an expert, the optimal returns and the pair counts have no data; the
            // rest is decided.
            let expert = ["C93 ", "C95 ", "C98 ", "C99 ", "C100 ", "C101 "]
                .iter()
                .any(|id| x.section.starts_with(id));
            let decided = matches!(x.verdict, Verdict::Reproduced | Verdict::Contradicted);
            assert!(
                if expert {
                    x.verdict == Verdict::NoData
                } else {
                    decided
                },
                "{}",
                x.ours
            );
            for cell in [&x.says, &x.ours] {
                assert!(!cell.replace("\\|", "").contains('|'), "{cell}");
            }
        }
    }
}
