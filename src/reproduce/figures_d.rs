//! Appendix D's figures from a study's runs: D1 (one optimizer for every policy group), D2–D3
//! (gradient norm per group with the return below it, without and with clipping), D4 (the
//! CQC policy on the sensor) and D5 (the QC policy on the sensors over L, λ and T), each
//! panel with its reference levels (the expert's return; GRAPE and no control for the sensor
//! at the panel's T).

use std::path::Path;

use anyhow::Result;

use super::appendix::{d5_name, D1_DECAY, D1_LR, D2_TASKS, D5_GRID};
use super::collect::{band, Results, RunResult};
use super::plan::{load_preset, Job, Presets};
use super::references::Grape;
use crate::plot::charts::{draw, Line, Panel, PALETTE};
use qgail_core::gail::config::GailConfig;
use qgail_core::gail::run_dir::{read_metrics, RunDir};

/// The gradient-norm groups of figures D2–D3 (θ_var, θ_ent, λ, w).
pub const D2_GROUPS: [(&str, &str); 4] = [
    ("var", "θ_var"),
    ("ent", "θ_ent"),
    ("enc", "λ"),
    ("out", "w"),
];

/// A panel of banded curves (mean ± std over seeds) of the evaluation return or QFI.
fn banded(title: &str, x_label: &str, runs: &[(String, Vec<&RunResult>)], qfi: bool) -> Panel {
    let pick = |e: &(usize, f64, f64, f64)| if qfi { e.3 } else { e.2 };
    let lines = runs
        .iter()
        .enumerate()
        .filter(|(_, (_, r))| !r.is_empty())
        .map(|(i, (name, r))| {
            Line::banded(
                format!("{name} (n = {})", r.len()),
                PALETTE[i % PALETTE.len()],
                &band(r, pick),
            )
        })
        .collect();
    Panel {
        title: title.into(),
        x_label: x_label.into(),
        y_label: if qfi { "QFI" } else { "evaluation return" }.into(),
        lines,
        ..Default::default()
    }
}

/// Dashed levels across the panel's x range.
fn add_levels(p: &mut Panel, levels: &[(String, f64)]) {
    let xs = p.lines.iter().flat_map(|l| l.points.iter().map(|q| q.0));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let (x0, x1) = if x0.is_finite() { (x0, x1) } else { (0.0, 1.0) };
    for (k, (name, y)) in levels.iter().enumerate() {
        p.lines
            .push(Line::level(name.clone(), PALETTE[3 + k], *y, x0, x1));
    }
}

/// GRAPE and no-control levels of a sensor config.
fn sensor_levels(cfg: &GailConfig, out: &Path) -> Result<Vec<(String, f64)>> {
    let g = Grape::cached(cfg, out)?;
    Ok(vec![
        (format!("GRAPE {:.4}", g.qfi), g.qfi),
        (
            format!("no control {:.4}", g.no_control_qfi),
            g.no_control_qfi,
        ),
    ])
}

/// The config a variant resolves to (preset + its overrides).
pub fn variant_config(
    configs: &Presets,
    jobs: &[Job],
    preset: &str,
    name: &str,
) -> Result<GailConfig> {
    let sets = jobs
        .iter()
        .find(|j| j.variant.preset == preset && j.variant.name == name)
        .map(|j| j.variant.sets.clone())
        .unwrap_or_default();
    configs.load(preset, &sets)
}

/// Figure D1: Acrobot-v1, per-group optimizers against one Adam for every group.
pub fn fig_d1(
    path: &Path,
    jobs: &[Job],
    res: &Results,
    configs: &Presets,
    label: &str,
) -> Result<()> {
    let p = "acrobot_qgail";
    let runs = vec![
        (
            "per-group Adam (preset, table D1)".to_string(),
            res.of(jobs, p, &super::appendix::d1_per_group_name()),
        ),
        (
            format!("single Adam, lr {D1_LR} fixed"),
            res.of(jobs, p, "single-fixed"),
        ),
        (
            format!("single Adam, lr {D1_LR} × {D1_DECAY}^i"),
            res.of(jobs, p, "single-decay"),
        ),
    ];
    let mut panel = banded("Acrobot-v1 (L = 2)", "environment steps", &runs, false);
    if let Some(e) = res.expert_level(&load_preset(configs, p)?) {
        add_levels(&mut panel, &[(format!("expert {e:.1}"), e)]);
    }
    draw(
        path,
        &format!("Figure D1: one optimizer for every policy group ({label})"),
        &[panel],
        1,
    )
}

/// Per iteration of one run: `(iteration, value of column name)` from its metrics.csv.
pub fn metric_series(run: &RunResult, column: &str) -> Vec<(f64, f64)> {
    let Ok((names, rows)) = read_metrics(&RunDir::at(run.dir.clone())) else {
        return Vec::new();
    };
    let (Some(i), Some(c)) = (
        names.iter().position(|n| n == "iteration"),
        names.iter().position(|n| n == column),
    ) else {
        return Vec::new();
    };
    rows.iter()
        .filter(|r| r[c].is_finite())
        .map(|r| (r[i], r[c]))
        .collect()
}

/// Whole columns of one run's metrics.csv, one value per iteration (NaN where a cell is
/// NaN or the column is missing).
pub fn metric_columns(run: &RunResult, columns: &[&str]) -> Vec<Vec<f64>> {
    let Ok((names, rows)) = read_metrics(&RunDir::at(run.dir.clone())) else {
        return Vec::new();
    };
    columns
        .iter()
        .map(|c| {
            let i = names.iter().position(|n| n == c);
            rows.iter().map(|r| i.map_or(f64::NAN, |i| r[i])).collect()
        })
        .collect()
}

/// The variants of figure D2 (`clipped = false`) or D3, with their legends.
pub fn d2_variants(clipped: bool) -> Vec<(&'static str, &'static str)> {
    if clipped {
        vec![
            ("zz-clip2", "clip to [−2, 2]"),
            ("zz-norm3", "‖g‖₂ ≤ 3 on θ_ent and λ"),
            (
                super::appendix::D3_BINDING,
                "‖g‖₂ ≤ 0.15 on θ_ent and λ (binds)",
            ),
        ]
    } else {
        vec![("zz-noclip", "no clipping")]
    }
}

/// Figures D2 / D3: per task and clipping variant, the per-iteration maximum gradient norm of
/// each group on the first seed (log scale), and the evaluation return over every seed.
pub fn fig_d2(path: &Path, jobs: &[Job], res: &Results, clipped: bool, label: &str) -> Result<()> {
    let mut panels = Vec::new();
    let mut k = 0u8;
    for (preset, layers) in D2_TASKS {
        for (name, legend) in d2_variants(clipped) {
            let runs = res.of(jobs, preset, name);
            let task = if preset.starts_with("acrobot") {
                "Acrobot-v1"
            } else {
                "MountainCar-v0"
            };
            let mut lines = Vec::new();
            if let Some(first) = runs.first() {
                for (j, (g, shown)) in D2_GROUPS.iter().enumerate() {
                    let s = metric_series(first, &format!("grad_norm_{g}_max"));
                    if !s.is_empty() {
                        lines.push(Line::new(*shown, PALETTE[j], s));
                    }
                }
            }
            let seed = runs
                .first()
                .map_or(String::new(), |r| format!(", seed {}", r.config.seed));
            panels.push(Panel {
                title: format!(
                    "({}) {task}, L = {layers}, {legend}: ‖g‖₂{seed}",
                    (b'a' + k) as char
                ),
                x_label: "iteration".into(),
                y_label: "max gradient norm per iteration".into(),
                lines,
                log_y: true,
                ..Default::default()
            });
            panels.push(banded(
                &format!("({}) {task}: average return", (b'a' + k + 1) as char),
                "environment steps",
                &[(legend.to_string(), runs)],
                false,
            ));
            k += 2;
        }
    }
    let what = if clipped {
        "D3: with clipping"
    } else {
        "D2: without clipping"
    };
    draw(
        path,
        &format!("Figure {what}, trainable ZZ entanglers ({label})"),
        &panels,
        2,
    )
}

/// Figure D4: the CQC policy on the dephasing sensor.
pub fn fig_d4(
    path: &Path,
    jobs: &[Job],
    res: &Results,
    configs: &Presets,
    out: &Path,
    label: &str,
) -> Result<()> {
    let p = "sensor_dephasing_cqc";
    let levels = sensor_levels(&load_preset(configs, p)?, out)?;
    let mut panels = Vec::new();
    let fixed = super::appendix::d4_fixed_name();
    for (k, (name, title)) in [
        (fixed.as_str(), "λ fixed, L = 4"),
        ("L4-trained", "λ trained, L = 4"),
        ("L10-trained", "λ trained, L = 10"),
    ]
    .iter()
    .enumerate()
    {
        let mut panel = banded(
            &format!("({}) CQC, {title}", (b'a' + k as u8) as char),
            "environment steps",
            &[("QGAIL (CQC)".to_string(), res.of(jobs, p, name))],
            true,
        );
        add_levels(&mut panel, &levels);
        panels.push(panel);
    }
    draw(
        path,
        &format!("Figure D4: CQC policy, dephasing sensor, T = 5 ({label})"),
        &panels,
        3,
    )
}

/// Figure D5: one panel per (sensor, T, L), λ fixed and trained in each.
pub fn fig_d5(
    path: &Path,
    jobs: &[Job],
    res: &Results,
    configs: &Presets,
    out: &Path,
    label: &str,
) -> Result<()> {
    let mut panels = Vec::new();
    let mut k = 0u8;
    for (preset, layers) in D5_GRID {
        for t in [5, 10] {
            let levels = sensor_levels(
                &variant_config(configs, jobs, preset, &d5_name(preset, t, 1, true))?,
                out,
            )?;
            for &l in layers {
                let runs: Vec<(String, Vec<&RunResult>)> = [false, true]
                    .iter()
                    .map(|&tr| {
                        let lam = if tr { "λ trained" } else { "λ fixed" };
                        (
                            lam.to_string(),
                            res.of(jobs, preset, &d5_name(preset, t, l, tr)),
                        )
                    })
                    .collect();
                let noise = if preset.contains("dephasing") {
                    "dephasing"
                } else {
                    "emission"
                };
                let letter = (b'a' + k) as char;
                let mut panel = banded(
                    &format!("({letter}) {noise}, T = {t}, L = {l}"),
                    "environment steps",
                    &runs,
                    true,
                );
                add_levels(&mut panel, &levels);
                panels.push(panel);
                k += 1;
            }
        }
    }
    draw(
        path,
        &format!("Figure D5: QC policy on the sensors over L, λ and T ({label})"),
        &panels,
        4,
    )
}
