//! The transfer study's results: per (preset, p, S, arm) the score under the device over the
//! seeds that have it (mean ± standard deviation over seeds), the device shots the arm spent
//! before its evaluation, and the iterations it trained; drawn by [`super::figure`] and
//! written as `transfer.csv` and a markdown table.

use std::fmt::Write as _;

use super::cells::{Arm, Cell};
use crate::reproduce::stats::{mean, std};

/// One arm of one cell on one seed, as measured.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    pub cell: Cell,
    pub shots: u64,
    pub arm: Arm,
    /// Mean score over the evaluation's episodes.
    pub score: f64,
    /// Device shots spent before the evaluation: (a) its own evaluation, (b) that and the
    /// fine-tuning, (c) its training.
    pub spent: f64,
    /// Iterations trained under noise (0 for (a)).
    pub iterations: usize,
}

/// A row: one (preset, p, S, arm) over its seeds.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub preset: String,
    pub p: f64,
    pub shots: u64,
    pub arm: Arm,
    pub seeds: Vec<u64>,
    pub score: f64,
    pub score_std: f64,
    pub spent: f64,
    pub spent_std: f64,
    pub iterations: f64,
    /// The noiseless parents' mean final score over the same seeds.
    pub noiseless: f64,
}

/// The rows of `points` in the order of first appearance; `noiseless(cell)` is the
/// parent's noiseless score.
pub fn rows(points: &[Point], noiseless: &dyn Fn(&Cell) -> f64) -> Vec<Row> {
    let mut out: Vec<Row> = Vec::new();
    for pt in points {
        let same = |r: &Row| {
            r.preset == pt.cell.preset && r.p == pt.cell.p && r.shots == pt.shots && r.arm == pt.arm
        };
        if out.iter().any(same) {
            continue;
        }
        let group: Vec<&Point> = points
            .iter()
            .filter(|q| {
                q.cell.preset == pt.cell.preset
                    && q.cell.p == pt.cell.p
                    && q.shots == pt.shots
                    && q.arm == pt.arm
            })
            .collect();
        let pick = |f: &dyn Fn(&Point) -> f64| group.iter().map(|q| f(q)).collect::<Vec<f64>>();
        let (scores, spent) = (pick(&|q| q.score), pick(&|q| q.spent));
        let base = pick(&|q| noiseless(&q.cell));
        out.push(Row {
            preset: pt.cell.preset.clone(),
            p: pt.cell.p,
            shots: pt.shots,
            arm: pt.arm,
            seeds: group.iter().map(|q| q.cell.seed).collect(),
            score: mean(&scores),
            score_std: std(&scores),
            spent: mean(&spent),
            spent_std: std(&spent),
            iterations: mean(&pick(&|q| q.iterations as f64)),
            noiseless: mean(&base),
        });
    }
    out
}

/// `transfer.csv`: one line per row.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "preset,p,shots,arm,seeds,score_mean,score_std,shots_spent_mean,shots_spent_std,iterations,noiseless\n",
    );
    for r in rows {
        let seeds: Vec<String> = r.seeds.iter().map(|x| x.to_string()).collect();
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{}",
            r.preset,
            r.p,
            r.shots,
            r.arm.name(),
            seeds.join(" "),
            r.score,
            r.score_std,
            r.spent,
            r.spent_std,
            r.iterations,
            r.noiseless
        );
    }
    s
}

/// Shot counts as `1.2G`, `450M`, `12k` (k/M as the other figures, G above).
pub fn shots_text(v: f64) -> String {
    if v >= 1e9 {
        let t = format!("{:.1}", v / 1e9);
        format!("{}G", t.strip_suffix(".0").unwrap_or(&t))
    } else {
        crate::plot::style::compact(v)
    }
}

/// The markdown table of `rows` (Arm::ALL order within each cell; S = `exact` for the
/// exact expectations, which spend no shots), with a line per cell of the grid that has no
/// result (`missing`).
pub fn markdown(rows: &[Row], missing: &[String]) -> String {
    let mut s = String::from(
        "| preset | p | S | arm | score under noise (mean ± std over seeds) | noiseless parent | shots spent | iterations | seeds |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let seeds: Vec<String> = r.seeds.iter().map(|x| x.to_string()).collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.2} ± {:.2} | {:.2} | {} | {} | {} |",
            r.preset,
            r.p,
            if r.shots == 0 {
                "exact".to_string()
            } else {
                r.shots.to_string()
            },
            r.arm.name(),
            r.score,
            r.score_std,
            r.noiseless,
            if r.shots == 0 {
                "—".to_string()
            } else {
                shots_text(r.spent)
            },
            if r.arm == Arm::Transferred {
                "—".to_string()
            } else {
                format!("{:.1}", r.iterations)
            },
            seeds.join(", ")
        );
    }
    if !missing.is_empty() {
        let _ = writeln!(s, "\nNot run (no result in the study folder):\n");
        for m in missing {
            let _ = writeln!(s, "- {m}");
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_average_over_seeds() {
        let cell = |seed| Cell {
            preset: "cartpole_qgail".into(),
            p: 0.1,
            seed,
        };
        let pt = |seed, score, spent| Point {
            cell: cell(seed),
            shots: 100,
            arm: Arm::FineTuned,
            score,
            spent,
            iterations: 5,
        };
        let r = rows(&[pt(0, 300.0, 10.0), pt(1, 400.0, 30.0)], &|_| 500.0);
        assert_eq!(r.len(), 1);
        assert_eq!(
            (r[0].score, r[0].spent, r[0].noiseless),
            (350.0, 20.0, 500.0)
        );
        assert_eq!(r[0].seeds, [0, 1]);
        assert!((r[0].score_std - 70.710678).abs() < 1e-5);
        let md = markdown(&r, &["acrobot_qgail p=0.1".into()]);
        assert!(md.contains("| cartpole_qgail | 0.1 | 100 | fine-tuned | 350.00 ± 70.71 | 500.00 | 20 | 5.0 | 0, 1 |"), "{md}");
        assert!(md.contains("- acrobot_qgail p=0.1"));
        assert_eq!(
            (shots_text(2.5e9), shots_text(1e10)),
            ("2.5G".into(), "10G".into())
        );
        assert!(csv(&r)
            .lines()
            .nth(1)
            .unwrap()
            .starts_with("cartpole_qgail,0.1,100,fine-tuned,0 1,350,"));
    }
}
