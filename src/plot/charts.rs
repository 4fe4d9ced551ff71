//! Multi-panel PNG figures: lines with mean ± std bands (translucent, under every line),
//! dashed reference levels and markers. Each panel keeps its legend in a column right of
//! its plotting area, and its optional inset below that legend, so neither hides data or
//! axis labels; the axes take the study's look from [`super::style`].

use std::path::Path;

use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::layout::{self, Grid};
use super::legend::{self, Entry, Marker};
use super::style::{self, CAPTION_FONT, TITLE_FONT};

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

/// One panel: axes, curves, and optionally a small inset chart (drawn beside the plotting
/// area, under the legend).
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
            let s = if s.is_finite() { s } else { 0.0 };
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

/// The y range of a log axis: the positive values (bands' lower edges included), padded
/// by 5 % of their decades on both sides, widened to whole decades when it spans fewer
/// than two (so that at least two ticks are labelled); `None` without a positive value.
fn log_bounds(p: &Panel) -> Option<(f64, f64)> {
    let ys = p.lines.iter().flat_map(|l| {
        l.points.iter().enumerate().flat_map(move |(k, &(_, y))| {
            let s = l.band.as_ref().map_or(0.0, |b| b[k]);
            [y - s, y + s, y]
        })
    });
    let (lo, hi) = ys
        .filter(|y| y.is_finite() && *y > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(y), b.max(y))
        });
    if !lo.is_finite() {
        return None;
    }
    let pad = (hi / lo).max(10.0).powf(0.05);
    Some(style::log_range(lo / pad, hi * pad))
}

/// The legend entries of a panel, in the order of its lines.
fn entries(p: &Panel) -> Vec<Entry> {
    p.lines
        .iter()
        .map(|l| Entry {
            dashed: l.dashed,
            band: l.band.is_some(),
            marker: l.markers.then_some(Marker::Circle),
            ..Entry::line(l.name.clone(), l.color)
        })
        .collect()
}

/// The polygon of a line's band, `y ± s`, its lower edge kept above `floor`.
fn band_polygon(l: &Line, band: &[f64], floor: f64) -> Vec<(f64, f64)> {
    let ok = |(&(x, y), s): (&(f64, f64), &f64)| x.is_finite() && y.is_finite() && s.is_finite();
    let rows: Vec<(f64, f64, f64)> = l
        .points
        .iter()
        .zip(band)
        .filter(|r| ok(*r))
        .map(|(&(x, y), &s)| (x, y, s))
        .collect();
    let mut poly: Vec<(f64, f64)> = rows.iter().map(|&(x, y, s)| (x, y + s)).collect();
    poly.extend(rows.iter().rev().map(|&(x, y, s)| (x, (y - s).max(floor))));
    poly
}

fn draw_panel(area: &DrawingArea<BitMapBackend, Shift>, p: &Panel, side_w: u32) -> Result<()> {
    let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw panel `{}`: {e}", p.title);
    let area = area
        .titled(&p.title, ("sans-serif", CAPTION_FONT))
        .map_err(|e| err(&e))?;
    let (w, h) = area.dim_in_pixel();
    let (plot, side) = area.split_horizontally(w.saturating_sub(side_w));
    draw_axes(&plot, p, false)?;
    let bottom = legend::draw(&side, &entries(p), layout::LEGEND_TOP)?;
    if let Some(inset) = &p.inset {
        let top = (bottom + layout::INSET_GAP).min(h as i32 / 2);
        let (_, below) = side.split_vertically(top);
        draw_axes(&below, inset, true)?;
    }
    Ok(())
}

/// The axes and curves of `p` on `area` (`small`: an inset, fewer ticks and no axis
/// descriptions).
fn draw_axes(area: &DrawingArea<BitMapBackend, Shift>, p: &Panel, small: bool) -> Result<()> {
    let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw panel `{}`: {e}", p.title);
    let (x0, x1, mut y0, mut y1) = bounds(p);
    if p.log_y {
        (y0, y1) = log_bounds(p).unwrap_or((y0.max(1e-3 * y1.max(1.0)), y1));
    }
    let mut b = ChartBuilder::on(area);
    if small {
        b.caption(&p.title, ("sans-serif", style::TICK_FONT));
    }
    b.margin(if small { 6 } else { 10 })
        .x_label_area_size(if small { 22 } else { 44 })
        .y_label_area_size(if small { 44 } else { 62 });
    let ticks = if small { (3, 4) } else { (6, 6) };
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            let mut m = chart.configure_mesh();
            style::mesh(&mut m, ticks);
            if !small {
                m.x_desc(p.x_label.as_str()).y_desc(p.y_label.as_str());
            }
            m.draw().map_err(|e| err(&e))?;
            // Every band first, so that no band covers another series' line.
            let alpha = style::band_alpha(p.lines.iter().filter(|l| l.band.is_some()).count());
            for l in &p.lines {
                if let Some(band) = &l.band {
                    let poly = band_polygon(l, band, y0);
                    chart
                        .draw_series(std::iter::once(Polygon::new(
                            poly,
                            l.color.mix(alpha).filled(),
                        )))
                        .map_err(|e| err(&e))?;
                }
            }
            for l in &p.lines {
                let pts: Vec<(f64, f64)> = l
                    .points
                    .iter()
                    .copied()
                    .filter(|(x, y)| x.is_finite() && y.is_finite())
                    .collect();
                let style = l.color.stroke_width(if l.dashed { 1 } else { 2 });
                if l.dashed {
                    let pieces = style::dashes(&pts, 30);
                    chart
                        .draw_series(pieces.iter().map(|d| PathElement::new(d.to_vec(), style)))
                        .map_err(|e| err(&e))?;
                } else {
                    chart
                        .draw_series(LineSeries::new(pts.clone(), style))
                        .map_err(|e| err(&e))?;
                }
                if l.markers {
                    let c = l.color;
                    chart
                        .draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))
                        .map_err(|e| err(&e))?;
                }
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
    Ok(())
}

/// Draw `panels` in a grid of `cols` columns under `title` into `path` (PNG); every panel
/// has a legend column as wide as the widest legend entry of the figure needs.
pub fn draw(path: &Path, title: &str, panels: &[Panel], cols: usize) -> Result<()> {
    super::register_font();
    let names = panels
        .iter()
        .flat_map(|p| p.lines.iter().map(|l| l.name.as_str()));
    let mut side_w = legend::column_width(legend::widest(names));
    if panels.iter().any(|p| p.inset.is_some()) {
        side_w = side_w.max(layout::INSET_SIDE_WIDTH);
    }
    let tallest = panels
        .iter()
        .map(|p| {
            let lines: Vec<usize> = entries(p)
                .iter()
                .map(|e| legend::wrap(&e.name, side_w, legend::measure).len())
                .collect();
            legend::height(&lines)
        })
        .max()
        .unwrap_or(0);
    let grid = Grid::new(panels.len(), cols, side_w, tallest);
    let (w, h) = grid.size(style::text_width(title, TITLE_FONT));
    crate::plot::save_png(path, (w, h), |root| {
        let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw {}: {e}", path.display());
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let root = root
            .titled(title, ("sans-serif", TITLE_FONT))
            .map_err(|e| err(&e))?;
        for (area, p) in root.split_evenly((grid.rows, grid.cols)).iter().zip(panels) {
            draw_panel(area, p, side_w)?;
        }
        root.present().map_err(|e| err(&e))?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legend_entries_mirror_how_each_line_is_drawn() {
        let mut m = Line::new("m", PALETTE[1], vec![(0.0, 1.0)]);
        m.markers = true;
        let p = Panel {
            lines: vec![
                Line::banded("b", PALETTE[0], &[(0.0, 1.0, 0.1)]),
                Line::level("l", PALETTE[3], 1.0, 0.0, 1.0),
                m,
            ],
            ..Default::default()
        };
        let e = entries(&p);
        let flags: Vec<(bool, bool, bool)> = e
            .iter()
            .map(|e| (e.band, e.dashed, e.marker.is_some()))
            .collect();
        assert_eq!(
            flags,
            [
                (true, false, false),
                (false, true, false),
                (false, false, true)
            ]
        );
    }

    #[test]
    fn the_same_panels_draw_byte_identical_pngs() -> Result<()> {
        let dir = tempfile::tempdir()?;
        let rows: Vec<(f64, f64, f64)> = (0..8).map(|i| (i as f64 * 1e5, i as f64, 0.5)).collect();
        let p = Panel {
            title: "(a)".into(),
            lines: vec![Line::banded("QGAIL (n = 2)", PALETTE[0], &rows)],
            ..Default::default()
        };
        let (a, b) = (dir.path().join("a.png"), dir.path().join("b.png"));
        draw(&a, "t", std::slice::from_ref(&p), 1)?;
        draw(&b, "t", &[p], 1)?;
        assert_eq!(std::fs::read(a)?, std::fs::read(b)?);
        Ok(())
    }

    #[test]
    fn a_log_axis_spans_the_positive_values_padded() {
        let p = Panel {
            lines: vec![Line::new(
                "n",
                PALETTE[0],
                vec![(0.0, -1.0), (1.0, 10.0), (2.0, 1000.0)],
            )],
            log_y: true,
            ..Default::default()
        };
        let (lo, hi) = log_bounds(&p).unwrap();
        let pad = 100f64.powf(0.05);
        assert!((lo - 10.0 / pad).abs() < 1e-9 && (hi - 1000.0 * pad).abs() < 1e-9);
        assert!(log_bounds(&Panel::default()).is_none());
        let mut narrow = p.clone();
        narrow.lines[0].points = vec![(0.0, 0.02), (1.0, 0.4)];
        let (lo, hi) = log_bounds(&narrow).unwrap();
        assert!(
            (lo - 0.01).abs() < 1e-12 && (hi - 1.0).abs() < 1e-12,
            "{lo} {hi}"
        );
    }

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
