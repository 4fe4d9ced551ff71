//! The transfer study's figure: one panel per (preset, shot budget S), the score under the
//! device (return, final QFI for the sensor) against the device shots spent (log scale,
//! k/M/G tick labels), a colour per noise strength p and a marker per arm — (a) circle,
//! (b) triangle, (c) square — with ± one standard deviation over seeds as error bars, (a)
//! joined to (b) by a line (the transfer path), the noiseless parents dashed; the legend in
//! its own column right of the panels, a light major grid and no minor grid.

use std::path::Path;

use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::cells::Arm;
use super::table::Row;
use crate::plot::charts::PALETTE;
use crate::plot::legend::{self, Entry, Marker};

fn color(strengths: &[f64], p: f64) -> RGBColor {
    let k = strengths.iter().position(|&q| q == p).unwrap_or(0);
    PALETTE[k % PALETTE.len()]
}

fn panel(
    area: &DrawingArea<BitMapBackend, Shift>,
    title: &str,
    y_label: &str,
    rows: &[&Row],
    strengths: &[f64],
) -> Result<()> {
    let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw panel `{title}`: {e}");
    let xs = || rows.iter().map(|r| r.spent).filter(|x| *x > 0.0);
    let (mut x0, mut x1) = (xs().fold(f64::INFINITY, f64::min), xs().fold(0.0, f64::max));
    if !x0.is_finite() {
        (x0, x1) = (1.0, 10.0);
    }
    let (x0, x1) = (x0 / 3.0, x1 * 3.0);
    let ys = || {
        rows.iter()
            .flat_map(|r| [r.score - r.score_std, r.score + r.score_std, r.noiseless])
            .filter(|y| y.is_finite())
    };
    let (mut y0, mut y1) = (
        ys().fold(f64::INFINITY, f64::min),
        ys().fold(f64::NEG_INFINITY, f64::max),
    );
    if !y0.is_finite() {
        // A panel without data (a cell not run): an empty unit box.
        (y0, y1) = (0.0, 1.0);
    } else if y1 - y0 < 1e-9 {
        (y0, y1) = (y0 - 0.5, y0 + 0.5);
    }
    let pad = 0.06 * (y1 - y0);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(58)
        .build_cartesian_2d((x0..x1).log_scale(), (y0 - pad)..(y1 + pad))
        .map_err(|e| err(&e))?;
    crate::plot::style::mesh(&mut chart.configure_mesh(), (6, 6))
        .x_desc("device shots spent before the evaluation")
        .y_desc(y_label)
        .draw()
        .map_err(|e| err(&e))?;
    if let Some(level) = rows.first().map(|r| r.noiseless).filter(|y| y.is_finite()) {
        let grey = RGBColor(110, 110, 110).stroke_width(1);
        let n = 40;
        let at = |k: usize| x0 * (x1 / x0).powf(k as f64 / n as f64);
        chart
            .draw_series(
                (0..n)
                    .step_by(2)
                    .map(|k| PathElement::new(vec![(at(k), level), (at(k + 1), level)], grey)),
            )
            .map_err(|e| err(&e))?;
    }
    for &p in strengths {
        let c = color(strengths, p);
        let of = |arm: Arm| rows.iter().find(|r| r.p == p && r.arm == arm);
        if let (Some(a), Some(b)) = (of(Arm::Transferred), of(Arm::FineTuned)) {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(a.spent, a.score), (b.spent, b.score)],
                    c.stroke_width(2),
                )))
                .map_err(|e| err(&e))?;
        }
        for arm in Arm::ALL {
            let Some(r) = of(arm) else { continue };
            if !(r.spent > 0.0 && r.score.is_finite()) {
                continue;
            }
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![
                        (r.spent, r.score - r.score_std),
                        (r.spent, r.score + r.score_std),
                    ],
                    c.stroke_width(2),
                )))
                .map_err(|e| err(&e))?;
            let (at, f) = ((r.spent, r.score), c.filled());
            match arm {
                Arm::Transferred => chart.draw_series(std::iter::once(Circle::new(at, 6, f))),
                Arm::FineTuned => chart.draw_series(std::iter::once(TriangleMarker::new(at, 8, f))),
                Arm::Scratch => chart.draw_series(std::iter::once(
                    EmptyElement::at(at) + Rectangle::new([(-5, -5), (5, 5)], f),
                )),
            }
            .map_err(|e| err(&e))?;
        }
    }
    Ok(())
}

/// Draw `rows` into `path`: a row of panels per preset (`presets`, with their y labels), a
/// column per shot budget; `note` lines go under the legend.
pub fn draw(
    path: &Path,
    title: &str,
    rows: &[Row],
    presets: &[(String, String)],
    shots: &[u64],
    strengths: &[f64],
    note: &[String],
) -> Result<()> {
    crate::plot::register_font();
    let (cols, nrows) = (shots.len().max(1), presets.len().max(1));
    let legend_w = 300;
    let size = (520 * cols as u32 + legend_w, 380 * nrows as u32 + 50);
    crate::plot::save_png(path, size, |root| {
        let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw {}: {e}", path.display());
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let root = root
            .titled(title, ("sans-serif", 20))
            .map_err(|e| err(&e))?;
        let (grid, legend) = root.split_horizontally(520 * cols as u32);
        let areas = grid.split_evenly((nrows, cols));
        for (i, (preset, y_label)) in presets.iter().enumerate() {
            for (j, &s) in shots.iter().enumerate() {
                let sel: Vec<&Row> = rows
                    .iter()
                    .filter(|r| &r.preset == preset && r.shots == s)
                    .collect();
                let t = format!("{preset}, S = {s} shots per basis");
                panel(&areas[i * cols + j], &t, y_label, &sel, strengths)?;
            }
        }
        let mut entries: Vec<Entry> = strengths
            .iter()
            .map(|&p| Entry::line(format!("depolarizing p = {p}"), color(strengths, p)))
            .collect();
        for arm in Arm::ALL {
            let (name, marker) = match arm {
                Arm::Transferred => ("(a) noiseless policy, transferred", Marker::Circle),
                Arm::FineTuned => ("(b) fine-tuned on the device", Marker::Triangle),
                Arm::Scratch => ("(c) from scratch, same budget", Marker::Square),
            };
            entries.push(Entry {
                no_line: true,
                marker: Some(marker),
                ..Entry::line(name, BLACK)
            });
        }
        entries.push(Entry {
            dashed: true,
            ..Entry::line("noiseless parents", RGBColor(110, 110, 110))
        });
        entries.push(Entry {
            no_line: true,
            ..Entry::line("bars: ± 1 std over seeds", BLACK)
        });
        let y = legend::draw(&legend, &entries, 60)?;
        legend::notes(&legend, note, y, (12, 12, 18))?;
        root.present().map_err(|e| err(&e))?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_a_png_with_missing_panels() -> Result<()> {
        let dir = tempfile::tempdir()?;
        let path = dir.path().join("t.png");
        let row = |arm, spent, score| Row {
            preset: "cartpole_qgail".into(),
            p: 0.1,
            shots: 100,
            arm,
            seeds: vec![0, 1],
            score,
            score_std: 20.0,
            spent,
            spent_std: 0.0,
            iterations: 5.0,
            noiseless: 500.0,
        };
        let rows = [
            row(Arm::Transferred, 5e6, 300.0),
            row(Arm::FineTuned, 2e9, 350.0),
            row(Arm::Scratch, 2.1e9, 40.0),
        ];
        let presets = [
            ("cartpole_qgail".to_string(), "return".to_string()),
            (
                "sensor_dephasing_qgail".to_string(),
                "final QFI".to_string(),
            ),
        ];
        draw(
            &path,
            "t",
            &rows,
            &presets,
            &[100, 1000],
            &[0.01, 0.1],
            &["n".into()],
        )?;
        assert!(crate::plot::is_whole_png(&path));
        Ok(())
    }
}
