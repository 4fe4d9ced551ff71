//! A run's `learning_curve.png` from its `metrics.csv`: evaluation return (or QFI for the
//! sensor) and the return of training episodes against environment steps, with the target
//! as a dashed line; the legend in its own column right of the plot, the axes in the
//! study's look ([`super::style`]).

use std::path::Path;

use anyhow::{anyhow, Result};
use plotters::prelude::*;
use qgail_core::gail::config::GailConfig;
use qgail_core::gail::run_dir::{read_metrics, RunDir, CURVE};

use super::legend::{self, Entry};
use super::register_font;
use super::style::{self, CAPTION_FONT, TITLE_FONT};

/// One plotted series: name, colour, (x, y) points (NaN y values are skipped).
pub struct Series<'a> {
    pub name: &'a str,
    pub color: RGBColor,
    pub points: Vec<(f64, f64)>,
}

/// Draw `series` against `x_label` into `path` (PNG, 900×560). `target` draws a dashed line.
pub fn plot_curves(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    target: Option<f64>,
) -> Result<()> {
    register_font();
    let pts: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) = (0.0f64, 1.0f64, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in &pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if let Some(t) = target {
        y0 = y0.min(t);
        y1 = y1.max(t);
    }
    if !y0.is_finite() {
        (y0, y1) = (0.0, 1.0);
    }
    if y1 - y0 < 1e-9 {
        y1 = y0 + 1.0;
    }
    let pad = 0.05 * (y1 - y0);
    let target_name = target.map(|t| format!("target {}", style::tick_label(t)));
    let mut entries: Vec<Entry> = series
        .iter()
        .map(|s| Entry::line(s.name, s.color))
        .collect();
    if let Some(name) = &target_name {
        entries.push(Entry {
            dashed: true,
            ..Entry::line(name.clone(), BLACK)
        });
    }
    let side_w = legend::column_width(legend::widest(entries.iter().map(|e| e.name.as_str())));
    crate::plot::save_png(path, (660 + side_w, 520), |root| {
        let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw {}: {e}", path.display());
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let root = root
            .titled(title, ("sans-serif", CAPTION_FONT.max(TITLE_FONT - 4)))
            .map_err(|e| err(&e))?;
        let (plot, side) = root.split_horizontally(660);
        let mut chart = ChartBuilder::on(&plot)
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(62)
            .build_cartesian_2d(x0..x1.max(x0 + 1.0), (y0 - pad)..(y1 + pad))
            .map_err(|e| err(&e))?;
        style::mesh(&mut chart.configure_mesh(), (6, 6))
            .x_desc(x_label)
            .y_desc(y_label)
            .draw()
            .map_err(|e| err(&e))?;
        for s in series {
            let line: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|(_, y)| y.is_finite())
                .collect();
            chart
                .draw_series(LineSeries::new(line, s.color.stroke_width(2)))
                .map_err(|e| err(&e))?;
        }
        if let Some(t) = target {
            let pieces = style::dashes(&[(x0, t), (x1, t)], 40);
            chart
                .draw_series(
                    pieces
                        .iter()
                        .map(|d| PathElement::new(d.to_vec(), BLACK.stroke_width(1))),
                )
                .map_err(|e| err(&e))?;
        }
        legend::draw(&side, &entries, 40)?;
        root.present().map_err(|e| err(&e))?;
        Ok(())
    })
}

/// Draw `learning_curve.png` from the run's `metrics.csv`.
pub fn write_curve(cfg: &GailConfig, run: &RunDir) -> Result<()> {
    let (names, rows) = read_metrics(run)?;
    let col = |n: &str| names.iter().position(|x| x == n);
    let (Some(xs), Some(ev), Some(tr), Some(qf)) = (
        col("env_steps"),
        col("eval_return"),
        col("train_return"),
        col("qfi"),
    ) else {
        anyhow::bail!("metrics.csv lacks the expected columns");
    };
    let pick = |c: usize| rows.iter().map(|r| (r[xs], r[c])).collect::<Vec<_>>();
    let series = if cfg.is_sensor() {
        vec![Series {
            name: "QFI (training episodes / evaluation)",
            color: RGBColor(31, 119, 180),
            points: pick(qf),
        }]
    } else {
        vec![
            Series {
                name: "evaluation return",
                color: RGBColor(31, 119, 180),
                points: pick(ev),
            },
            Series {
                name: "training episodes' return",
                color: RGBColor(255, 127, 14),
                points: pick(tr),
            },
        ]
    };
    let title = format!(
        "{} — {} ({:?} policy), seed {}",
        cfg.env,
        cfg.algo.name(),
        cfg.policy.kind,
        cfg.seed
    );
    let y = if cfg.is_sensor() {
        "QFI"
    } else {
        "true return"
    };
    plot_curves(
        &run.file(CURVE),
        &title,
        "environment steps",
        y,
        &series,
        Some(cfg.target),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_a_png() -> Result<()> {
        let dir = tempfile::tempdir()?;
        let p = dir.path().join("c.png");
        let s = Series {
            name: "eval",
            color: BLUE,
            points: vec![(0.0, 10.0), (1000.0, f64::NAN), (2000.0, 400.0)],
        };
        plot_curves(
            &p,
            "CartPole-v1 qgail",
            "env steps",
            "return",
            &[s],
            Some(475.0),
        )?;
        let bytes = std::fs::read(&p)?;
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(bytes.len() > 5000);
        Ok(())
    }
}
