//! The one look of every qgail figure: tick labels (k/M/G on large values, no trailing
//! ".0", no long float tails), a light major grid and no minor grid, the fonts' sizes and
//! the translucency of the ± std bands. Every chart configures its axes through [`mesh`],
//! so changing the look is one edit here.

use plotters::chart::MeshStyle;
use plotters::coord::ranged1d::Ranged;
use plotters::prelude::*;

/// The colour of the major grid lines (light grey).
pub const GRID: RGBColor = RGBColor(228, 228, 228);

/// The opacity of a ± std band drawn under its line.
pub const BAND_ALPHA: f64 = 0.2;

/// The opacity of each band of a panel with `n` bands: [`BAND_ALPHA`] for up to four,
/// fainter beyond, so that overlapping bands (a layer sweep's ten) never turn opaque.
pub fn band_alpha(n: usize) -> f64 {
    if n <= 4 {
        BAND_ALPHA
    } else {
        (BAND_ALPHA * 4.0 / n as f64).max(0.06)
    }
}

/// Font sizes (pixels) of a figure's title, a panel's caption, axis descriptions, tick
/// labels and legend entries.
pub const TITLE_FONT: u32 = 22;
pub const CAPTION_FONT: u32 = 16;
pub const DESC_FONT: u32 = 14;
pub const TICK_FONT: u32 = 13;
pub const LEGEND_FONT: u32 = 13;

/// The significant digits a tick label keeps at most.
const SIG_DIGITS: usize = 4;

/// An axis tick's text: `0 → 0`, `1500 → 1.5k`, `600000 → 600k`, `1.2e6 → 1.2M`,
/// `3e9 → 3G`, `0.30000000000000004 → 0.3`, `12.5 → 12.5`, `2.5e-4 → 2.5e-4`; at most four
/// significant digits, trailing zeros (and a bare ".") dropped, values within 1e-12 of
/// zero (the rounding residue of a tick at zero) written "0".
pub fn tick_label(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v.abs() < 1e-12 {
        return "0".into();
    }
    // Round to the significant digits first, so that 999 960 becomes 1M and not 1000k.
    let r: f64 = format!("{:.*e}", SIG_DIGITS - 1, v).parse().unwrap_or(v);
    let a = r.abs();
    if a < 1e-3 {
        let s = format!("{:.*e}", SIG_DIGITS - 2, r);
        let (mantissa, exp) = s.split_once('e').unwrap_or((&s, "0"));
        return format!("{}e{exp}", trim_zeros(mantissa));
    }
    let (scaled, suffix) = if a >= 1e9 {
        (r / 1e9, "G")
    } else if a >= 1e6 {
        (r / 1e6, "M")
    } else if a >= 1e3 {
        (r / 1e3, "k")
    } else {
        (r, "")
    };
    // Decimals so that the label keeps SIG_DIGITS significant digits.
    let magnitude = scaled.abs().log10().floor() as i32;
    let decimals = (SIG_DIGITS as i32 - 1 - magnitude).max(0) as usize;
    format!("{}{suffix}", trim_zeros(&format!("{scaled:.decimals$}")))
}

/// A tick label of an axis that counts (qubits, layers): whole values only, the others
/// left blank.
pub fn integer_tick_label(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 {
        tick_label(v.round())
    } else {
        String::new()
    }
}

/// A number in running text or a table, one decimal before k/M: `1234 → 1.2k`,
/// `2.5e6 → 2.5M`, `40 → 40`, `12.7 → 13`, `0.5 → 0.5` (figures' ticks use
/// [`tick_label`]).
pub fn compact(v: f64) -> String {
    let trim = |s: String| {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    let a = v.abs();
    if a >= 1e6 {
        format!("{}M", trim(format!("{:.1}", v / 1e6)))
    } else if a >= 1e3 {
        format!("{}k", trim(format!("{:.1}", v / 1e3)))
    } else if a >= 10.0 || a == 0.0 {
        format!("{v:.0}")
    } else {
        trim(format!("{v:.2}"))
    }
}

fn tick_of(v: &f64) -> String {
    tick_label(*v)
}

fn trim_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

/// Give a chart's mesh the study's look: a light major grid, no minor grid, the tick and
/// axis-description fonts, `n_ticks` labels per axis at most, and [`tick_label`] on both
/// axes. The caller adds the axis descriptions and draws.
pub fn mesh<'m, 'a, 'b, X, Y, DB>(
    m: &'m mut MeshStyle<'a, 'b, X, Y, DB>,
    n_ticks: (usize, usize),
) -> &'m mut MeshStyle<'a, 'b, X, Y, DB>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
    DB: DrawingBackend,
{
    m.bold_line_style(GRID)
        .light_line_style(TRANSPARENT)
        .axis_style(BLACK)
        .x_labels(n_ticks.0)
        .y_labels(n_ticks.1)
        .x_label_formatter(&tick_of)
        .y_label_formatter(&tick_of)
        .label_style(("sans-serif", TICK_FONT))
        .axis_desc_style(("sans-serif", DESC_FONT))
}

/// The range `lo..hi` (both positive) of a log axis, widened to whole decades when it
/// spans fewer than two, where the axis would carry one tick label at most.
pub fn log_range(lo: f64, hi: f64) -> (f64, f64) {
    if hi / lo < 100.0 {
        (
            10f64.powf(lo.log10().floor()),
            10f64.powf(hi.log10().ceil()),
        )
    } else {
        (lo, hi)
    }
}

/// The pixel width of `text` in the embedded font at `size` pixels (the font must be
/// registered; a rough estimate if measuring fails).
pub fn text_width(text: &str, size: u32) -> u32 {
    ("sans-serif", size)
        .into_font()
        .box_size(text)
        .map_or(text.chars().count() as u32 * size * 3 / 5, |s| s.0)
}

/// The pieces of a dashed line through `points`: every segment cut into `cuts` equal
/// parts, every other one kept (in data coordinates, so a dash is as long as its share of
/// the segment).
pub fn dashes(points: &[(f64, f64)], cuts: usize) -> Vec<[(f64, f64); 2]> {
    let cuts = cuts.max(1);
    points
        .windows(2)
        .flat_map(|w| {
            let at = move |u: f64| {
                (
                    w[0].0 + (w[1].0 - w[0].0) * u,
                    w[0].1 + (w[1].1 - w[0].1) * u,
                )
            };
            (0..cuts)
                .step_by(2)
                .map(move |k| [at(k as f64 / cuts as f64), at((k + 1) as f64 / cuts as f64)])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_use_k_m_g_and_no_trailing_zeros() {
        for (v, want) in [
            (0.0, "0"),
            (-0.0, "0"),
            (5.551115123125783e-17, "0"),
            (1.0, "1"),
            (40.0, "40"),
            (100.0, "100"),
            (250.0, "250"),
            (-500.0, "-500"),
            (1000.0, "1k"),
            (1500.0, "1.5k"),
            (1250.0, "1.25k"),
            (-1500.0, "-1.5k"),
            (20000.0, "20k"),
            (600000.0, "600k"),
            (999_960.0, "1M"),
            (1_200_000.0, "1.2M"),
            (1_250_000.0, "1.25M"),
            (2.5e6, "2.5M"),
            (3e9, "3G"),
        ] {
            assert_eq!(tick_label(v), want, "{v}");
        }
    }

    #[test]
    fn tick_labels_of_small_floats_are_short() {
        for (v, want) in [
            (0.5, "0.5"),
            (0.30000000000000004, "0.3"),
            (0.1 + 0.2 - 0.3 + 0.25, "0.25"),
            (2.25, "2.25"),
            (12.5, "12.5"),
            (0.012345678, "0.01235"),
            (0.001, "0.001"),
            (2.5e-4, "2.5e-4"),
            (1e-5, "1e-5"),
            (-3.2e-6, "-3.2e-6"),
            (2.71649265, "2.716"),
        ] {
            assert_eq!(tick_label(v), want, "{v}");
        }
        assert_eq!(tick_label(f64::NAN), "NaN");
    }

    #[test]
    fn narrow_log_ranges_widen_to_whole_decades() {
        let close = |a: (f64, f64), b: (f64, f64)| {
            (a.0 / b.0 - 1.0).abs() < 1e-12 && (a.1 / b.1 - 1.0).abs() < 1e-12
        };
        assert!(close(log_range(0.02, 0.4), (0.01, 1.0)));
        assert!(close(log_range(0.01, 0.1), (0.01, 0.1)));
        assert!(close(log_range(30.0, 2000.0), (10.0, 10_000.0)));
        assert!(close(log_range(2.0, 5000.0), (2.0, 5000.0)));
    }

    #[test]
    fn bands_fade_when_many_overlap() {
        assert_eq!(band_alpha(1), BAND_ALPHA);
        assert_eq!(band_alpha(4), BAND_ALPHA);
        assert!((band_alpha(8) - BAND_ALPHA / 2.0).abs() < 1e-12);
        assert_eq!(band_alpha(100), 0.06);
    }

    #[test]
    fn integer_ticks_blank_the_fractional_ones() {
        assert_eq!(integer_tick_label(3.0), "3");
        assert_eq!(integer_tick_label(3.0000000001), "3");
        assert_eq!(integer_tick_label(2.5), "");
    }

    #[test]
    fn compact_numbers_keep_one_decimal_before_k_and_m() {
        for (v, want) in [
            (0.0, "0"),
            (0.5, "0.5"),
            (2.25, "2.25"),
            (12.7, "13"),
            (40.0, "40"),
            (1000.0, "1k"),
            (1250.0, "1.2k"),
            (2.5e6, "2.5M"),
        ] {
            assert_eq!(compact(v), want, "{v}");
        }
    }

    #[test]
    fn dashes_keep_every_other_piece() {
        let d = dashes(&[(0.0, 0.0), (4.0, 8.0)], 4);
        assert_eq!(d, vec![[(0.0, 0.0), (1.0, 2.0)], [(2.0, 4.0), (3.0, 6.0)]]);
        assert!(dashes(&[(0.0, 0.0)], 4).is_empty());
        assert_eq!(dashes(&[(0.0, 0.0), (1.0, 1.0), (2.0, 0.0)], 2).len(), 2);
    }
}
