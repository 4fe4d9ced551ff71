//! The robustness plot: two panels, the metric against noise strength (left) and against
//! shots on a log axis (right), each with the noiseless level (dashed) and the
//! random-policy level (dotted); points carry ± one standard error. Headless (plotters'
//! bitmap backend) with the embedded font of [`crate::plot`].

use std::ops::Range;
use std::path::Path;

use anyhow::{anyhow, Result};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

use super::study::{Level, RobustnessTable};

/// The trained policy's colour and the random policy's level colour.
const BLUE_POLICY: RGBColor = RGBColor(30, 80, 200);
const RED_RANDOM: RGBColor = RGBColor(200, 30, 30);

/// The legend column, right of both panels.
fn legend_column<DB: DrawingBackend>(area: &DrawingArea<DB, plotters::coord::Shift>) -> Result<()> {
    use crate::plot::legend::{draw, Entry, Marker};
    let entries = [
        Entry {
            marker: Some(Marker::Circle),
            ..Entry::line("trained policy (± 1 standard error)", BLUE_POLICY)
        },
        Entry {
            dashed: true,
            ..Entry::line("noiseless", BLACK)
        },
        Entry {
            dashed: true,
            ..Entry::line("random policy", RED_RANDOM)
        },
    ];
    draw(area, &entries, 60)?;
    Ok(())
}

/// The y range covering every mean ± error and both levels, padded by 5 %.
fn y_range(t: &RobustnessTable) -> Range<f64> {
    let pts = t.vs_strength.iter().chain(&t.vs_shots);
    let ys = pts
        .flat_map(|l| [l.mean - l.std_err, l.mean + l.std_err])
        .chain([t.noiseless.mean, t.random.mean])
        .filter(|y| y.is_finite());
    let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
        (a.min(y), b.max(y))
    });
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let pad = 0.05 * (hi - lo).max(1e-9);
    (lo - pad)..(hi + pad)
}

/// One panel: `points` against x in `xs`, the two levels across it.
fn panel<DB: DrawingBackend, X>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    t: &RobustnessTable,
    xs: X,
    x_span: (f64, f64),
    log: bool,
    x_label: &str,
    points: &[Level],
) -> Result<()>
where
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
{
    let err = |e: &dyn std::fmt::Display| anyhow!("drawing the robustness plot: {e}");
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(xs, y_range(t))
        .map_err(|e| err(&e))?;
    crate::plot::style::mesh(&mut chart.configure_mesh(), (6, 6))
        .x_desc(x_label)
        .y_desc(format!("mean {}", t.metric))
        .draw()
        .map_err(|e| err(&e))?;
    let (x0, x1) = x_span;
    for (level, name, style) in [
        (t.noiseless.mean, "noiseless", BLACK.stroke_width(2)),
        (t.random.mean, "random policy", RED_RANDOM.stroke_width(2)),
    ] {
        let dash = if name == "noiseless" { 30 } else { 80 };
        let segs: Vec<PathElement<(f64, f64)>> = (0..dash)
            .filter(|k| k % 2 == 0)
            .map(|k| {
                let f = |j: usize| {
                    let u = j as f64 / dash as f64;
                    if log {
                        x0 * (x1 / x0).powf(u)
                    } else {
                        x0 + (x1 - x0) * u
                    }
                };
                PathElement::new(vec![(f(k), level), (f(k + 1), level)], style)
            })
            .collect();
        chart.draw_series(segs).map_err(|e| err(&e))?;
    }
    let blue = BLUE_POLICY;
    let line: Vec<(f64, f64)> = points.iter().map(|l| (l.x, l.mean)).collect();
    chart
        .draw_series(LineSeries::new(line, blue.stroke_width(2)))
        .map_err(|e| err(&e))?;
    let bars = points.iter().filter(|l| l.std_err.is_finite()).map(|l| {
        let (lo, hi) = (l.mean - l.std_err, l.mean + l.std_err);
        PathElement::new(vec![(l.x, lo), (l.x, hi)], blue.stroke_width(1))
    });
    chart.draw_series(bars).map_err(|e| err(&e))?;
    let dots = points
        .iter()
        .map(|l| Circle::new((l.x, l.mean), 3, blue.filled()));
    chart.draw_series(dots).map_err(|e| err(&e))?;
    Ok(())
}

fn span(points: &[Level], log: bool) -> (f64, f64) {
    let xs = points.iter().map(|l| l.x).filter(|x| !log || *x > 0.0);
    let (a, b) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    match (a.is_finite(), log) {
        (false, true) => (1.0, 10.0),
        (false, false) => (0.0, 1.0),
        (true, true) if b <= a => crate::plot::style::log_range(a / 2.0, b * 2.0),
        (true, true) => crate::plot::style::log_range(a, b),
        (true, false) if b <= a => (a - 0.5, b + 0.5),
        _ => (a, b),
    }
}

/// Draw `t` into `path` (PNG, 1440×520: two panels and the legend column right of them).
pub fn plot_robustness(t: &RobustnessTable, path: &Path) -> Result<()> {
    crate::plot::register_font();
    let err = |e: &dyn std::fmt::Display| anyhow!("cannot draw {}: {e}", path.display());
    crate::plot::save_png(path, (1440, 520), |root| {
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let title = format!(
            "{}: trained QGAIL policy on a noisy device ({} episodes per point)",
            t.env, t.episodes
        );
        let root = root
            .titled(&title, ("sans-serif", 20))
            .map_err(|e| err(&e))?;
        let (panels, side) = root.split_horizontally(1200);
        let (left, right) = panels.split_horizontally(600);
        legend_column(&side)?;
        // A log axis for strengths when every one is positive (p = 0 has no place on it).
        let log = !t.vs_strength.is_empty() && t.vs_strength.iter().all(|l| l.x > 0.0);
        let (a, b) = span(&t.vs_strength, log);
        let label = format!("{} rate p per gate (exact expectations)", t.family.name());
        if log {
            panel(
                &left,
                t,
                (a..b).log_scale(),
                (a, b),
                true,
                &label,
                &t.vs_strength,
            )?;
        } else {
            panel(&left, t, a..b, (a, b), false, &label, &t.vs_strength)?;
        }
        let (a, b) = span(&t.vs_shots, true);
        let label = "shots per measurement basis (noiseless gates)";
        panel(
            &right,
            t,
            (a..b).log_scale(),
            (a, b),
            true,
            label,
            &t.vs_shots,
        )?;
        root.present().map_err(|e| err(&e))?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::study::NoiseFamily;

    #[test]
    fn writes_a_png_with_and_without_points() -> Result<()> {
        let l = |x: f64, mean: f64| Level {
            x,
            mean,
            std_err: 2.0,
        };
        let mut t = RobustnessTable {
            env: "CartPole-v1".into(),
            metric: "return".into(),
            family: NoiseFamily::Depolarizing,
            episodes: 10,
            noiseless: l(f64::NAN, 480.0),
            random: l(f64::NAN, 22.0),
            vs_strength: vec![l(0.0, 480.0), l(0.1, 300.0), l(0.3, 40.0)],
            vs_shots: vec![l(10.0, 100.0), l(1000.0, 470.0)],
        };
        let dir = tempfile::tempdir()?;
        for (i, name) in ["a.png", "b.png"].iter().enumerate() {
            let p = dir.path().join(name);
            plot_robustness(&t, &p)?;
            let bytes = std::fs::read(&p)?;
            assert_eq!(&bytes[1..4], b"PNG", "case {i}");
            (t.vs_strength, t.vs_shots) = (vec![], vec![]);
        }
        Ok(())
    }
}
