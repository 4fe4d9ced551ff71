//! One panel of values against the number of qubits (integer x ticks only), with the
//! legend in its own column right of the data, in the study's look ([`super::style`]: a
//! light major grid, no minor grid, k/M tick labels) (`qgail sensor scaling`).

use std::path::Path;

use anyhow::{anyhow, Result};
use plotters::prelude::*;

use super::charts::Line;
use super::legend::{self, Entry, Marker};
use super::style;

/// Draw `lines` (x = number of qubits) into `path` (PNG, 1100×560) under `title`; the points
/// of the lines numbered in `labelled` carry their values, and `note` is printed under the
/// legend.
pub fn draw_vs_qubits(
    path: &Path,
    title: &str,
    lines: &[Line],
    labelled: &[usize],
    note: &[String],
) -> Result<()> {
    super::register_font();
    let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw {}: {e}", path.display());
    let pts = || lines.iter().flat_map(|l| l.points.iter().copied());
    let n_max = pts().map(|p| p.0).fold(1.0, f64::max);
    let y_max = pts().map(|p| p.1).fold(0.0, f64::max).max(1.0) * 1.06;
    super::save_png(path, (1100, 560), |root| {
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let root = root
            .titled(title, ("sans-serif", 20))
            .map_err(|e| err(&e))?;
        let (plot, legend) = root.split_horizontally(780);
        let mut chart = ChartBuilder::on(&plot)
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(0.75..n_max + 0.25, 0.0..y_max)
            .map_err(|e| err(&e))?;
        let whole = |v: &f64| style::integer_tick_label(*v);
        style::mesh(&mut chart.configure_mesh(), (n_max as usize, 8))
            .x_desc("number of qubits n")
            .y_desc("QFI F(T)")
            .x_label_formatter(&whole)
            .disable_x_mesh()
            .draw()
            .map_err(|e| err(&e))?;
        for l in lines {
            let style = l.color.stroke_width(if l.dashed { 2 } else { 3 });
            if l.dashed {
                let pieces = style::dashes(&l.points, 24);
                chart
                    .draw_series(pieces.iter().map(|d| PathElement::new(d.to_vec(), style)))
                    .map_err(|e| err(&e))?;
            } else {
                chart
                    .draw_series(LineSeries::new(l.points.clone(), style))
                    .map_err(|e| err(&e))?;
            }
            if l.markers {
                let c = l.color;
                chart
                    .draw_series(l.points.iter().map(|&p| Circle::new(p, 5, c.filled())))
                    .map_err(|e| err(&e))?;
            }
        }
        // Values: at each n the highest labelled point's above left, the others' below
        // right; a point already labelled at the same place is not labelled again.
        let label_font = ("sans-serif", 14).into_font();
        let labelled: Vec<&Line> = labelled.iter().filter_map(|&k| lines.get(k)).collect();
        let mut done: Vec<(f64, f64)> = Vec::new();
        for l in &labelled {
            let style = label_font.clone().color(&l.color);
            for &(x, y) in &l.points {
                if done
                    .iter()
                    .any(|q| (x - q.0).abs() + (y - q.1).abs() < 1e-9)
                {
                    continue;
                }
                done.push((x, y));
                let top = labelled
                    .iter()
                    .flat_map(|m| m.points.iter())
                    .all(|q| (q.0 - x).abs() > 1e-9 || q.1 <= y);
                let at = if top { (-40, -26) } else { (10, 4) };
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at((x, y)) + Text::new(format!("{y:.1}"), at, style.clone()),
                    ))
                    .map_err(|e| err(&e))?;
            }
        }
        // The legend, in its own column.
        let entries: Vec<Entry> = lines
            .iter()
            .map(|l| Entry {
                dashed: l.dashed,
                marker: l.markers.then_some(Marker::Circle),
                ..Entry::line(l.name.clone(), l.color)
            })
            .collect();
        let below = legend::draw(&legend, &entries, 80)?;
        legend::notes(&legend, note, below, (10, 13, 20))?;
        root.present().map_err(|e| err(&e))?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::charts::PALETTE;

    #[test]
    fn draws_a_png() -> Result<()> {
        let dir = tempfile::tempdir()?;
        let path = dir.path().join("q.png");
        let mut a = Line::new(
            "GRAPE",
            PALETTE[0],
            vec![(1.0, 15.2), (2.0, 45.9), (3.0, 89.3)],
        );
        a.markers = true;
        let mut b = Line::new(
            "SQL",
            PALETTE[2],
            vec![(1.0, 15.2), (2.0, 30.4), (3.0, 45.7)],
        );
        b.dashed = true;
        draw_vs_qubits(&path, "test", &[a, b], &[0], &["a note".into()])?;
        assert!(crate::plot::is_whole_png(&path));
        Ok(())
    }
}
