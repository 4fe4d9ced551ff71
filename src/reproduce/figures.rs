//! Figures 3, 4 and 5 of the paper from a study's runs, with the expert's level (and, on
//! the sensor, the GRAPE optimum and the no-control QFI computed here) on every panel.

use std::path::Path;

use anyhow::Result;

use super::collect::{band, Results, RunResult};
use super::main_text::{fig5_width, paper_name, sweep_name};
use super::plan::{load_preset, Job, Presets, CLASSIC, SENSORS};
use super::references::Grape;
use crate::plot::charts::{draw, Line, Panel, PALETTE};
use qgail_core::gail::config::GailConfig;

/// "seeds a–b" (or "QUICK …") for a figure's title.
pub fn seeds_label(quick: bool, seeds: &[u64]) -> String {
    let s = match (seeds.first(), seeds.last()) {
        (Some(a), Some(b)) if a != b => format!("seeds {a}–{b}"),
        (Some(a), _) => format!("seed {a}"),
        _ => String::new(),
    };
    if quick {
        format!("{s}, QUICK (shortened budgets, not a result)")
    } else {
        s
    }
}

fn x_range(lines: &[Line]) -> (f64, f64) {
    let xs = lines.iter().flat_map(|l| l.points.iter().map(|p| p.0));
    let (a, b) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    if a.is_finite() {
        (a, b)
    } else {
        (0.0, 1.0)
    }
}

/// A learning-curve panel of QGAIL and GAIL over seeds (evaluation return, or QFI).
fn curves(
    title: &str,
    runs: &[(&str, Vec<&RunResult>)],
    qfi: bool,
    levels: &[(String, f64)],
) -> Panel {
    let pick = |e: &(usize, f64, f64, f64)| if qfi { e.3 } else { e.2 };
    let mut lines: Vec<Line> = runs
        .iter()
        .enumerate()
        .filter(|(_, (_, r))| !r.is_empty())
        .map(|(i, (name, r))| {
            Line::banded(
                format!("{name} (n = {})", r.len()),
                PALETTE[i],
                &band(r, pick),
            )
        })
        .collect();
    let (x0, x1) = x_range(&lines);
    for (k, (name, y)) in levels.iter().enumerate() {
        lines.push(Line::level(name.clone(), PALETTE[3 + k], *y, x0, x1));
    }
    Panel {
        title: title.into(),
        x_label: "environment steps".into(),
        y_label: if qfi {
            "QFI".into()
        } else {
            "evaluation return".into()
        },
        lines,
        ..Default::default()
    }
}

/// Figure 3: (a–c) QGAIL and GAIL on the classic tasks, (d–f) the layer sweeps (mean
/// curves with their ± std bands over seeds; solid λ trained, dashed λ fixed).
pub fn fig3(
    path: &Path,
    jobs: &[Job],
    res: &Results,
    configs: &Presets,
    seeds: &[u64],
    quick: bool,
) -> Result<()> {
    let mut panels = Vec::new();
    for (k, stem) in CLASSIC.iter().enumerate() {
        let cfg = load_preset(configs, &format!("{stem}_qgail"))?;
        let (q, g) = headline_runs(jobs, res, configs, stem)?;
        let mut levels = vec![(format!("target {}", cfg.target), cfg.target)];
        if let Some(e) = res.expert_level(&cfg) {
            levels.push((format!("expert {e:.1}"), e));
        }
        let title = format!(
            "({}) {} (QGAIL L = {})",
            (b'a' + k as u8) as char,
            cfg.env,
            cfg.policy.layers
        );
        panels.push(curves(&title, &[("QGAIL", q), ("GAIL", g)], false, &levels));
    }
    for (k, stem) in CLASSIC.iter().enumerate() {
        let cfg = load_preset(configs, &format!("{stem}_qgail"))?;
        let mut lines = Vec::new();
        for l in 1..=5usize {
            for trained in [true, false] {
                let name = sweep_name(&cfg, &format!("{stem}_qgail"), l, trained);
                let runs = res.of(jobs, &format!("{stem}_qgail"), &name);
                if runs.is_empty() {
                    continue;
                }
                let rows = band(&runs, |e| e.2);
                let lam = if trained { "λ trained" } else { "λ fixed" };
                let enc = if l == 1 { ", encode-first" } else { "" };
                let mut line =
                    Line::banded(format!("L = {l}, {lam}{enc}"), PALETTE[(l - 1) % 5], &rows);
                line.dashed = !trained;
                lines.push(line);
            }
        }
        panels.push(Panel {
            title: format!("({}) {}: layers", (b'd' + k as u8) as char, cfg.env),
            x_label: "environment steps".into(),
            y_label: "mean evaluation return".into(),
            lines,
            ..Default::default()
        });
    }
    draw(
        path,
        &format!(
            "Figure 3: QGAIL and classical GAIL on classic control ({})",
            seeds_label(quick, seeds)
        ),
        &panels,
        3,
    )
}

/// One deterministic episode of the best run's policy: its controls, one row per step
/// ([`RunResult::replay`]).
fn best_controls(runs: &[&RunResult]) -> Result<Option<(Vec<Vec<f64>>, f64)>> {
    let Some(best) = runs.iter().max_by(|a, b| a.score().total_cmp(&b.score())) else {
        return Ok(None);
    };
    let r = best.replay()?;
    Ok(Some((r.controls, r.qfi.unwrap_or(f64::NAN))))
}

/// Box-shaped controls: every step's amplitude held over its interval of width `dt`.
fn steps(rows: &[Vec<f64>], j: usize, dt: f64) -> Vec<(f64, f64)> {
    rows.iter()
        .enumerate()
        .flat_map(|(k, r)| {
            let u = r.get(j).copied().unwrap_or(f64::NAN);
            [(k as f64 * dt, u), ((k + 1) as f64 * dt, u)]
        })
        .collect()
}

/// Figure 4: QFI per step count for QGAIL and GAIL with GRAPE and no-control levels and the
/// average-return inset (a, c), and the best QGAIL agent's controls beside GRAPE's (b, d).
pub fn fig4(
    path: &Path,
    jobs: &[Job],
    res: &Results,
    configs: &Presets,
    out: &Path,
    seeds: &[u64],
    quick: bool,
) -> Result<()> {
    let mut panels = Vec::new();
    for (k, stem) in SENSORS.iter().enumerate() {
        let cfg: GailConfig = load_preset(configs, &format!("{stem}_qgail"))?;
        let grape = Grape::cached(&cfg, out)?;
        let (q, g) = headline_runs(jobs, res, configs, stem)?;
        let levels = vec![
            (format!("GRAPE {:.4}", grape.qfi), grape.qfi),
            (
                format!("no control {:.4}", grape.no_control_qfi),
                grape.no_control_qfi,
            ),
        ];
        let mut a = curves(
            &format!(
                "({}) {}: QFI (T = 5, Δt = 0.1)",
                (b'a' + 2 * k as u8) as char,
                cfg.env
            ),
            &[("QGAIL", q.clone()), ("GAIL", g.clone())],
            true,
            &levels,
        );
        let mut inset = curves(
            "average return",
            &[("QGAIL", q.clone()), ("GAIL", g)],
            false,
            &[],
        );
        inset.x_label.clear();
        inset.y_label.clear();
        a.inset = Some(Box::new(inset));
        panels.push(a);
        let dt = 0.1;
        let mut lines = Vec::new();
        let mut title = format!(
            "({}) controls: best QGAIL agent vs GRAPE",
            (b'b' + 2 * k as u8) as char
        );
        if let Some((rows, qfi)) = best_controls(&q)? {
            title.push_str(&format!(" (agent QFI {qfi:.4})"));
            // Emission needs no Pauli-Z control: only the first two amplitudes are shown.
            let shown = if stem.contains("emission") {
                2
            } else {
                rows.first().map_or(0, Vec::len)
            };
            for (j, &color) in PALETTE.iter().enumerate().take(shown) {
                lines.push(Line::new(format!("agent u{j}"), color, steps(&rows, j, dt)));
                let mut gl = Line::new(format!("GRAPE u{j}"), color, steps(&grape.controls, j, dt));
                gl.dashed = true;
                lines.push(gl);
            }
        }
        panels.push(Panel {
            title,
            x_label: "time t".into(),
            y_label: "control amplitude".into(),
            lines,
            ..Default::default()
        });
    }
    draw(
        path,
        &format!(
            "Figure 4: QGAIL for the quantum sensor ({})",
            seeds_label(quick, seeds)
        ),
        &panels,
        2,
    )
}

/// One row of figure 5: task, observation dimension, and the policy parameters of QGAIL
/// (L = 3, CZ), QGAIL (L = 3, ZZ) and GAIL (one hidden layer of 32/64/64/128).
pub type ParamRow = (String, usize, usize, usize, usize);

/// Figure 5's rows, counted from the models themselves.
pub fn param_table(configs: &Presets) -> Result<Vec<ParamRow>> {
    let mut rows = Vec::new();
    for stem in ["mountaincar", "cartpole", "acrobot", "sensor_dephasing"] {
        let base = load_preset(configs, &format!("{stem}_qgail"))?;
        let task = qgail_core::tasks::task(&base.env)?;
        let (obs, space) = (task.observation_space().dim(), task.action_space());
        let count = |sets: &[String]| -> Result<usize> {
            let mut cfg = base.clone();
            let t = qgail_core::overrides::apply(&cfg, toml::Table::new(), sets)?;
            cfg = t;
            let p = qgail_core::gail::build::build_policy(
                &cfg,
                obs,
                &space,
                &mut qgail_core::rng::rng(0),
                &candle_core::Device::Cpu,
            )?;
            Ok(p.num_params())
        };
        let l3 = |e: &str| {
            vec![
                "policy.layers=3".to_string(),
                format!("policy.entangler={e}"),
                "policy.convention=paper".into(),
            ]
        };
        let cz = count(&l3("cz"))?;
        let zz = count(&l3("zz"))?;
        let gail = count(&[
            "policy.kind=mlp".into(),
            format!("policy.hidden=[{}]", fig5_width(obs)),
            "policy.input_scale=[]".into(),
        ])?;
        rows.push((base.env.clone(), obs, cz, zz, gail));
    }
    Ok(rows)
}

/// Figure 5: policy parameters against observation dimension.
pub fn fig5(path: &Path, configs: &Presets) -> Result<()> {
    let rows = param_table(configs)?;
    let series = [
        ("QGAIL, L = 3, CZ", 2),
        ("QGAIL, L = 3, ZZ", 3),
        ("GAIL, one hidden layer (32/64/64/128)", 4),
    ];
    let lines = series
        .iter()
        .enumerate()
        .map(|(i, (name, col))| {
            let pts = rows
                .iter()
                .map(|r| (r.1 as f64, [r.2, r.3, r.4][col - 2] as f64))
                .collect();
            let mut l = Line::new(*name, PALETTE[i], pts);
            l.markers = true;
            l
        })
        .collect();
    let panel = Panel {
        title: "policy parameters (MountainCar 2, CartPole 4, Acrobot 6, sensor 8 inputs)".into(),
        x_label: "observation dimension".into(),
        y_label: "parameters".into(),
        lines,
        log_y: true,
        ..Default::default()
    };
    draw(
        path,
        "Figure 5: parameters of the QGAIL and GAIL policies",
        &[panel],
        1,
    )
}

/// The runs of a task's headline cells, QGAIL's and GAIL's: the paper's Algorithm 1
/// ([`paper_name`]), which figures 3 and 4 show and the paper's claims judge.
pub(super) fn headline_runs<'a>(
    jobs: &'a [Job],
    res: &'a Results,
    configs: &Presets,
    stem: &str,
) -> Result<(Vec<&'a RunResult>, Vec<&'a RunResult>)> {
    let cell = |preset: String| -> Result<Vec<&'a RunResult>> {
        let cfg = load_preset(configs, &preset)?;
        Ok(res.of(jobs, &preset, &paper_name(&cfg, &preset)))
    };
    Ok((
        cell(format!("{stem}_qgail"))?,
        cell(format!("{stem}_gail"))?,
    ))
}
