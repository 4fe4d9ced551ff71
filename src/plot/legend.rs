//! Legends drawn in their own area beside (or below) the plotting area, never over the
//! data: one row per entry (a swatch, then its name wrapped to the area's width), and the
//! arithmetic that sizes that area.

use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::style::{BAND_ALPHA, LEGEND_FONT};

/// The height of one text line of a legend (pixels).
pub const ROW: i32 = 18;
/// The space between two entries (pixels).
pub const GAP: i32 = 5;
/// The width of an entry's swatch and the space after it (pixels).
pub const SWATCH: i32 = 34;
/// The narrowest and widest legend column (pixels).
pub const MIN_WIDTH: u32 = 150;
pub const MAX_WIDTH: u32 = 300;

/// A marker drawn on a swatch (and on the points of its series).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Triangle,
    Square,
}

/// One legend entry: how its series is drawn and its name.
#[derive(Clone, Debug)]
pub struct Entry {
    pub name: String,
    pub color: RGBColor,
    /// No line at all (a marker only).
    pub no_line: bool,
    pub dashed: bool,
    /// A translucent ± std band behind the line.
    pub band: bool,
    pub marker: Option<Marker>,
}

impl Entry {
    /// A solid line of `color`.
    pub fn line(name: impl Into<String>, color: RGBColor) -> Self {
        Self {
            name: name.into(),
            color,
            no_line: false,
            dashed: false,
            band: false,
            marker: None,
        }
    }
}

/// `text` cut at spaces into lines no wider than `max_px` as `measure` counts them (a word
/// wider than that stays whole on its own line).
pub fn wrap(text: &str, max_px: u32, measure: impl Fn(&str) -> u32) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for word in text.split(' ').filter(|w| !w.is_empty()) {
        match lines.last_mut() {
            Some(last) if measure(&format!("{last} {word}")) <= max_px => {
                last.push(' ');
                last.push_str(word);
            }
            _ => lines.push(word.to_string()),
        }
    }
    if lines.is_empty() {
        lines.push(String::new());
    }
    lines
}

/// The width of a legend column whose widest name measures `widest_px`: swatch, name and
/// margins, between [`MIN_WIDTH`] and [`MAX_WIDTH`] (longer names wrap).
pub fn column_width(widest_px: u32) -> u32 {
    (widest_px + SWATCH as u32 + 16).clamp(MIN_WIDTH, MAX_WIDTH)
}

/// The height the entries take whose names wrap into `lines[k]` lines each.
pub fn height(lines: &[usize]) -> i32 {
    lines.iter().map(|&n| n.max(1) as i32 * ROW + GAP).sum()
}

fn font() -> TextStyle<'static> {
    ("sans-serif", LEGEND_FONT).into_font().color(&BLACK)
}

/// The pixel width of `text` in the legend's font (the embedded font must be registered).
pub fn measure(text: &str) -> u32 {
    super::style::text_width(text, LEGEND_FONT)
}

/// The widest of `names` in the legend's font.
pub fn widest<'s>(names: impl IntoIterator<Item = &'s str>) -> u32 {
    names.into_iter().map(measure).max().unwrap_or(0)
}

/// Draw `entries` down `area` from `top` (pixels), each name wrapped to the area's width;
/// returns the y below the last entry.
pub fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
    top: i32,
) -> Result<i32> {
    let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw a legend: {e}");
    let (w, _) = area.dim_in_pixel();
    let text_w = (w as i32 - SWATCH - 8).max(40) as u32;
    let mut y = top;
    for e in entries {
        let mid = y + ROW / 2;
        let (x0, x1) = (6, SWATCH - 6);
        if e.band {
            area.draw(&Rectangle::new(
                [(x0, mid - 6), (x1, mid + 6)],
                e.color.mix(BAND_ALPHA).filled(),
            ))
            .map_err(|e| err(&e))?;
        }
        if !e.no_line {
            let style = e.color.stroke_width(if e.dashed { 1 } else { 2 });
            let pieces: Vec<(i32, i32)> = if e.dashed {
                (x0..x1).step_by(6).map(|x| (x, (x + 3).min(x1))).collect()
            } else {
                vec![(x0, x1)]
            };
            for (a, b) in pieces {
                area.draw(&PathElement::new(vec![(a, mid), (b, mid)], style))
                    .map_err(|e| err(&e))?;
            }
        }
        let c = ((x0 + x1) / 2, mid);
        let f = e.color.filled();
        match e.marker {
            Some(Marker::Circle) => area.draw(&Circle::new(c, 4, f)),
            Some(Marker::Triangle) => area.draw(&TriangleMarker::new(c, 6, f)),
            Some(Marker::Square) => {
                area.draw(&Rectangle::new([(c.0 - 4, c.1 - 4), (c.0 + 4, c.1 + 4)], f))
            }
            None => Ok(()),
        }
        .map_err(|e| err(&e))?;
        let lines = wrap(&e.name, text_w, measure);
        for (k, line) in lines.iter().enumerate() {
            let ty = y + 2 + k as i32 * ROW;
            area.draw(&Text::new(line.clone(), (SWATCH, ty), font()))
                .map_err(|e| err(&e))?;
        }
        y += lines.len() as i32 * ROW + GAP;
    }
    Ok(y)
}

/// Grey notes under a legend drawn down to `top`: line `k` of `lines` at
/// `(x, top + 16 + spacing · k)`, in a sans-serif font of `size` pixels.
pub fn notes<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    lines: &[String],
    top: i32,
    (x, size, spacing): (i32, u32, i32),
) -> Result<()> {
    let font = ("sans-serif", size)
        .into_font()
        .color(&RGBColor(80, 80, 80));
    for (k, line) in lines.iter().enumerate() {
        let y = top + 16 + spacing * k as i32;
        area.draw(&Text::new(line.clone(), (x, y), font.clone()))
            .map_err(|e| anyhow!("cannot draw a legend's note: {e}"))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chars(s: &str) -> u32 {
        s.chars().count() as u32 * 10
    }

    #[test]
    fn wrapping_cuts_at_spaces_within_the_width() {
        assert_eq!(
            wrap("L = 1, λ trained", 200, chars),
            vec!["L = 1, λ trained"]
        );
        assert_eq!(
            wrap("per-group Adam (preset, table D1)", 150, chars),
            vec!["per-group Adam", "(preset, table", "D1)"]
        );
        assert_eq!(wrap("a  b", 30, chars), vec!["a b"]);
        assert_eq!(wrap("unbreakable", 30, chars), vec!["unbreakable"]);
        assert_eq!(wrap("", 30, chars), vec![""]);
    }

    #[test]
    fn the_column_is_clamped_and_heights_add_up() {
        assert_eq!(column_width(0), MIN_WIDTH);
        assert_eq!(column_width(200), 200 + SWATCH as u32 + 16);
        assert_eq!(column_width(10_000), MAX_WIDTH);
        assert_eq!(height(&[1, 2, 0]), 4 * ROW + 3 * GAP);
        assert_eq!(height(&[]), 0);
    }
}
