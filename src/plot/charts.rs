//! Multi-panel PNG figures: lines with mean ± std bands,
//! dashed reference levels, markers, and an optional inset per panel.

use std::path::Path;

use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One curve of a panel.
#[derive(Clone, Debug)]
pub struct Line {
    pub name: String,
    pub color: RGBColor,
    pub points: Vec<(f64, f64)>,
    /// ± this around each point, shaded (same length as `points`).
    pub band: Option<Vec<f64>>,
    pub dashed: bool,
    pub markers: bool,
}

impl Line {
    pub fn new(name: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Self {
        Self {
            name: name.into(),
            color,
            points,
            band: None,
            dashed: false,
            markers: false,
        }
    }
    /// A mean curve with its ± std band from `(x, mean, std)` rows.
    pub fn banded(name: impl Into<String>, color: RGBColor, rows: &[(f64, f64, f64)]) -> Self {
        let mut l = Self::new(name, color, rows.iter().map(|r| (r.0, r.1)).collect());
        l.band = Some(rows.iter().map(|r| r.2).collect());
        l
    }
    /// A horizontal dashed level from `x0` to `x1`.
    pub fn level(name: impl Into<String>, color: RGBColor, y: f64, x0: f64, x1: f64) -> Self {
        let mut l = Self::new(name, color, vec![(x0, y), (x1, y)]);
        l.dashed = true;
        l
    }
}

/// One panel: axes, curves, and optionally a small inset chart in its lower right corner.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub lines: Vec<Line>,
    pub inset: Option<Box<Panel>>,
    pub log_y: bool,
}

/// The colours of the study's series, in order.
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

fn bounds(p: &Panel) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for l in &p.lines {
        for (k, &(x, y)) in l.points.iter().enumerate() {
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            let s = l.band.as_ref().map_or(0.0, |b| b[k]);
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y - s);
            y1 = y1.max(y + s);
        }
    }
    if !x0.is_finite() {
        return (0.0, 1.0, 0.0, 1.0);
    }
    if x1 - x0 < 1e-12 {
        x1 = x0 + 1.0;
    }
    if y1 - y0 < 1e-12 {
        y1 = y0 + 1.0;
    }
    let pad = 0.05 * (y1 - y0);
    (x0, x1, y0 - pad, y1 + pad)
}

fn draw_panel(area: &DrawingArea<BitMapBackend, Shift>, p: &Panel, small: bool) -> Result<()> {
    let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw panel `{}`: {e}", p.title);
    let (x0, x1, mut y0, y1) = bounds(p);
    if p.log_y {
        y0 = y0.max(1e-3 * y1.max(1.0));
    }
    let (font, title) = if small { (11, 12) } else { (13, 16) };
    let mut b = ChartBuilder::on(area);
    b.caption(&p.title, ("sans-serif", title))
        .margin(if small { 4 } else { 10 })
        .x_label_area_size(if small { 18 } else { 36 })
        .y_label_area_size(if small { 34 } else { 56 });
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(p.x_label.as_str())
                .y_desc(p.y_label.as_str())
                .label_style(("sans-serif", font))
                .x_labels(if small { 3 } else { 6 })
                .y_labels(if small { 3 } else { 6 })
                .draw()
                .map_err(|e| err(&e))?;
            for l in &p.lines {
                let pts: Vec<(f64, f64)> = l
                    .points
                    .iter()
                    .copied()
                    .filter(|(x, y)| x.is_finite() && y.is_finite())
                    .collect();
                if let Some(band) = &l.band {
                    let mut poly: Vec<(f64, f64)> = l
                        .points
                        .iter()
                        .zip(band)
                        .map(|(&(x, y), s)| (x, y + s))
                        .collect();
                    poly.extend(
                        l.points
                            .iter()
                            .zip(band)
                            .rev()
                            .map(|(&(x, y), s)| (x, (y - s).max(y0))),
                    );
                    chart
                        .draw_series(std::iter::once(Polygon::new(
                            poly,
                            l.color.mix(0.18).filled(),
                        )))
                        .map_err(|e| err(&e))?;
                }
                let color = l.color;
                let style = color.stroke_width(if l.dashed { 1 } else { 2 });
                if l.dashed {
                    let dashes: Vec<PathElement<(f64, f64)>> = pts
                        .windows(2)
                        .flat_map(|w| {
                            (0..30).filter(|k| k % 2 == 0).map(move |k| {
                                let t = |u: f64| {
                                    (
                                        w[0].0 + (w[1].0 - w[0].0) * u,
                                        w[0].1 + (w[1].1 - w[0].1) * u,
                                    )
                                };
                                PathElement::new(
                                    vec![t(k as f64 / 30.0), t((k + 1) as f64 / 30.0)],
                                    style,
                                )
                            })
                        })
                        .collect();
                    chart
                        .draw_series(dashes)
                        .map_err(|e| err(&e))?
                        .label(l.name.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], style));
                } else {
                    chart
                        .draw_series(LineSeries::new(pts.clone(), style))
                        .map_err(|e| err(&e))?
                        .label(l.name.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], style));
                }
                if l.markers {
                    chart
                        .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                        .map_err(|e| err(&e))?;
                }
            }
            if !small {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 11))
                    .position(SeriesLabelPosition::UpperLeft)
                    .draw()
                    .map_err(|e| err(&e))?;
            }
        }};
    }
    if p.log_y {
        body!(b
            .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
            .map_err(|e| err(&e))?);
    } else {
        body!(b.build_cartesian_2d(x0..x1, y0..y1).map_err(|e| err(&e))?);
    }
    if let Some(inset) = &p.inset {
        let (w, h) = area.dim_in_pixel();
        let (iw, ih) = (w as i32 * 2 / 5, h as i32 * 2 / 5);
        let sub = area.margin(h as i32 - ih - 44, 8, w as i32 - iw - 8, 44);
        sub.fill(&WHITE.mix(0.9)).map_err(|e| err(&e))?;
        draw_panel(&sub, inset, true)?;
    }
    Ok(())
}

/// Draw `panels` in a grid of `cols` columns under `title` into `path` (PNG).
pub fn draw(path: &Path, title: &str, panels: &[Panel], cols: usize) -> Result<()> {
    super::register_font();
    let cols = cols.max(1);
    let rows = panels.len().div_ceil(cols).max(1);
    let title_w = 12 * title.chars().count() as u32 + 40;
    let (w, h) = ((560 * cols as u32).max(title_w), 420 * rows as u32 + 40);
    crate::plot::save_png(path, (w, h), |root| {
        let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw {}: {e}", path.display());
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let root = root
            .titled(title, ("sans-serif", 22))
            .map_err(|e| err(&e))?;
        for (area, p) in root.split_evenly((rows, cols)).iter().zip(panels) {
            draw_panel(area, p, false)?;
        }
        root.present().map_err(|e| err(&e))?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grid_with_bands_levels_markers_and_an_inset_is_a_png() -> Result<()> {
        let dir = tempfile::tempdir()?;
        let path = dir.path().join("f.png");
        let rows: Vec<(f64, f64, f64)> = (0..20)
            .map(|i| (i as f64 * 100.0, (i as f64).sqrt(), 0.3))
            .collect();
        let mut a = Panel {
            title: "(a)".into(),
            x_label: "steps".into(),
            y_label: "return".into(),
            lines: vec![
                Line::banded("QGAIL", PALETTE[0], &rows),
                Line::level("expert", PALETTE[3], 4.0, 0.0, 1900.0),
            ],
            ..Default::default()
        };
        a.inset = Some(Box::new(a.clone()));
        let mut m = Line::new(
            "params",
            PALETTE[1],
            vec![(2.0, 10.0), (4.0, 100.0), (8.0, 1000.0)],
        );
        m.markers = true;
        let b = Panel {
            title: "(b)".into(),
            lines: vec![m],
            log_y: true,
            ..Default::default()
        };
        draw(&path, "test figure", &[a, b], 2)?;
        let bytes = std::fs::read(&path)?;
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(bytes.len() > 10_000, "{} bytes", bytes.len());
        Ok(())
    }
}
