//! The verdict rule of `results.md`, stated once (docs/results/claims.md, "Verdicts") and
//! applied by code to every row.
//!
//! Each group of runs (one score per seed) is summarised by its interquartile mean (IQM);
//! intervals are 95 % percentile-bootstrap intervals (2 000 seeded resamples): of the IQM
//! for a threshold claim, of the difference d = IQM(A) − IQM(B) for a comparison, each arm
//! resampled from its own seeds. A threshold T is oriented so that "meets T" means the claim
//! holds (a return ≥ T, or a step count ≤ T); the tolerance is δ = [`TOLERANCE`] × |T|.
//!
//! | verdict | threshold claim | "A beats B" | "no difference" (margin ±δ) |
//! |---|---|---|---|
//! | reproduced | n ≥ 5, the IQM meets T, the CI's far end within δ of T | n ≥ 5, the CI of d above 0 | n ≥ 5, the CI of d inside ±δ |
//! | partly | the IQM meets T, the CI's far end more than δ short; or n < 5 | d > 0, the CI includes 0; or n < 5 | the CI includes 0 but passes ±δ; or n < 5 and \|d\| ≤ δ |
//! | not reproduced | the IQM misses T, the CI still reaches it; or n < 5; or a departing row | d ≤ 0, the CI includes 0; or n < 5; or a departing row | the CI excludes 0 without lying outside ±δ; or n < 5 and \|d\| > δ; or a departing row |
//! | contradicted | n ≥ 5, a faithful row, the whole CI misses T | n ≥ 5, a faithful row, the CI of d below 0 | n ≥ 5, a faithful row, the CI of d outside ±δ |
//!
//! "A does not beat B" is the negation of "A beats B": reproduced when d ≤ 0 and the CI of d
//! is not wholly above 0, partly when d > 0 but the CI includes 0, contradicted (faithful
//! rows, n ≥ 5) when the CI of d is wholly above 0. A claim that must hold for several groups
//! at once takes its weakest part's verdict ([`all`]).

use super::stats::{iqm, iqm_ci, iqm_diff_ci, Estimate};

/// Fewest runs per group for an interval, and for "reproduced" or "contradicted".
pub const MIN_RUNS: usize = 5;

/// The tolerance δ as a fraction of the threshold's magnitude.
pub const TOLERANCE: f64 = 0.05;

/// Bootstrap resamples of every interval (seeded with 0).
pub const RESAMPLES: usize = 2000;

/// A verdict on a claim.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    Reproduced,
    Partly,
    NotReproduced,
    /// The data exclude the claim.
    Contradicted,
    /// A group has no runs.
    NoData,
}

impl Verdict {
    /// The word in the table.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::Partly => "partly reproduced",
            Verdict::NotReproduced => "not reproduced",
            Verdict::Contradicted => "**contradicted**",
            Verdict::NoData => "no data",
        }
    }
}

/// Which way a score is better.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Better {
    Higher,
    /// e.g. steps to the target.
    Lower,
}

impl Better {
    fn sign(self) -> f64 {
        match self {
            Better::Higher => 1.0,
            Better::Lower => -1.0,
        }
    }
}

/// Whether a row tests a claim on what the claim is about (the paper's Algorithm 1 for the
/// paper's claims; our improvement for ours): only such a row can contradict it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Row {
    Faithful,
    /// A row that departs from the claim's setting (a preset with a warm start, say).
    Departing,
}

/// `Contradicted` unless the row departs, where it is `NotReproduced`.
fn contradicted(row: Row) -> Verdict {
    match row {
        Row::Faithful => Verdict::Contradicted,
        Row::Departing => Verdict::NotReproduced,
    }
}

/// An estimate flipped so that larger is better.
fn oriented(e: Estimate, way: Better) -> (f64, f64, f64) {
    let s = way.sign();
    let (a, b) = (s * e.lo, s * e.hi);
    (s * e.value, a.min(b), a.max(b))
}

/// "The runs meet `t`" (≥ t for `Higher`, ≤ t for `Lower`).
pub fn meets(x: &[f64], t: f64, way: Better, row: Row) -> Verdict {
    if x.is_empty() {
        return Verdict::NoData;
    }
    let s = way.sign();
    let delta = TOLERANCE * t.abs();
    if x.len() < MIN_RUNS {
        return if s * iqm(x) >= s * t {
            Verdict::Partly
        } else {
            Verdict::NotReproduced
        };
    }
    let (v, lo, hi) = oriented(iqm_ci(x, RESAMPLES, 0), way);
    let t = s * t;
    if v >= t {
        if lo >= t - delta {
            Verdict::Reproduced
        } else {
            Verdict::Partly
        }
    } else if hi >= t {
        Verdict::NotReproduced
    } else {
        contradicted(row)
    }
}

/// d = IQM(a) − IQM(b), oriented so that positive favours `a`, with its interval; `None`
/// with an empty group.
fn difference(a: &[f64], b: &[f64], way: Better) -> Option<(f64, f64, f64)> {
    if a.is_empty() || b.is_empty() {
        return None;
    }
    Some(oriented(iqm_diff_ci(a, b, RESAMPLES, 0), way))
}

fn few(a: &[f64], b: &[f64]) -> bool {
    a.len() < MIN_RUNS || b.len() < MIN_RUNS
}

/// "`a` beats `b`".
pub fn beats(a: &[f64], b: &[f64], way: Better, row: Row) -> Verdict {
    let Some((d, lo, hi)) = difference(a, b, way) else {
        return Verdict::NoData;
    };
    if few(a, b) {
        return if d > 0.0 {
            Verdict::Partly
        } else {
            Verdict::NotReproduced
        };
    }
    if lo > 0.0 {
        Verdict::Reproduced
    } else if hi < 0.0 {
        contradicted(row)
    } else if d > 0.0 {
        Verdict::Partly
    } else {
        Verdict::NotReproduced
    }
}

/// "`a` does not beat `b`" (e.g. more layers do not help).
pub fn does_not_beat(a: &[f64], b: &[f64], way: Better, row: Row) -> Verdict {
    let Some((d, lo, _)) = difference(a, b, way) else {
        return Verdict::NoData;
    };
    if few(a, b) {
        return if d <= 0.0 {
            Verdict::Partly
        } else {
            Verdict::NotReproduced
        };
    }
    if lo > 0.0 {
        contradicted(row)
    } else if d <= 0.0 {
        Verdict::Reproduced
    } else {
        Verdict::Partly
    }
}

/// "`a` and `b` do not differ", within the margin ±`delta`.
pub fn no_difference(a: &[f64], b: &[f64], delta: f64, row: Row) -> Verdict {
    let Some((d, lo, hi)) = difference(a, b, Better::Higher) else {
        return Verdict::NoData;
    };
    if few(a, b) {
        return if d.abs() <= delta {
            Verdict::Partly
        } else {
            Verdict::NotReproduced
        };
    }
    if lo >= -delta && hi <= delta {
        Verdict::Reproduced
    } else if hi < -delta || lo > delta {
        contradicted(row)
    } else if lo <= 0.0 && hi >= 0.0 {
        Verdict::Partly
    } else {
        Verdict::NotReproduced
    }
}

/// A claim about a statistic that has no interval here (a spread over seeds, a median
/// gradient norm, a count of drops): reproduced when it holds with at least [`MIN_RUNS`]
/// runs in its smallest group, partly when it holds on fewer, not reproduced when it fails;
/// never contradicted, since nothing bounds the statistic's own sampling error.
pub fn pattern(holds: bool, smallest_group: usize) -> Verdict {
    match (smallest_group, holds) {
        (0, _) => Verdict::NoData,
        (_, false) => Verdict::NotReproduced,
        (n, true) if n >= MIN_RUNS => Verdict::Reproduced,
        _ => Verdict::Partly,
    }
}

/// A claim that must hold for several groups at once: contradicted if any part is, else
/// the weakest part's verdict.
pub fn all(parts: &[Verdict]) -> Verdict {
    let rank = |v: &Verdict| match v {
        Verdict::NoData => 0,
        Verdict::Contradicted => 1,
        Verdict::NotReproduced => 2,
        Verdict::Partly => 3,
        Verdict::Reproduced => 4,
    };
    parts
        .iter()
        .copied()
        .min_by_key(rank)
        .unwrap_or(Verdict::NoData)
}

#[cfg(test)]
mod tests {
    use super::*;

    const F: Row = Row::Faithful;

    #[test]
    fn a_threshold_is_judged_by_the_iqm_and_its_interval() {
        let at = |v: f64| vec![v; 10];
        let up = Better::Higher;
        assert_eq!(meets(&at(480.0), 475.0, up, F), Verdict::Reproduced);
        assert_eq!(meets(&at(400.0), 475.0, up, F), Verdict::Contradicted);
        assert_eq!(
            meets(&at(400.0), 475.0, up, Row::Departing),
            Verdict::NotReproduced
        );
        // Eight seeds at 500, two far below: the IQM meets T, the interval reaches lower.
        let mixed = [
            500.0, 500.0, 500.0, 500.0, 500.0, 500.0, 500.0, 500.0, 40.0, 20.0,
        ];
        assert_eq!(meets(&mixed, 475.0, up, F), Verdict::Partly);
        // Half the seeds at 500: the IQM misses T, the interval still reaches it.
        let half = [
            500.0, 500.0, 500.0, 500.0, 500.0, 100.0, 90.0, 80.0, 70.0, 60.0,
        ];
        assert_eq!(meets(&half, 475.0, up, F), Verdict::NotReproduced);
        // Fewer than five runs: never reproduced or contradicted.
        assert_eq!(meets(&[500.0; 4], 475.0, up, F), Verdict::Partly);
        assert_eq!(meets(&[100.0; 4], 475.0, up, F), Verdict::NotReproduced);
        assert_eq!(meets(&[], 475.0, up, F), Verdict::NoData);
        // Negative thresholds: δ is a fraction of the magnitude.
        assert_eq!(meets(&at(-104.0), -110.0, up, F), Verdict::Reproduced);
        // "Does not reach −110" is the threshold with the other orientation.
        assert_eq!(
            meets(&at(-150.0), -110.0, Better::Lower, F),
            Verdict::Reproduced
        );
        assert_eq!(
            meets(&at(-100.0), -110.0, Better::Lower, F),
            Verdict::Contradicted
        );
        // Step counts: fewer is better.
        assert_eq!(
            meets(&at(120_000.0), 150_000.0, Better::Lower, F),
            Verdict::Reproduced
        );
    }

    #[test]
    fn comparisons_read_the_interval_of_the_difference() {
        let a: Vec<f64> = (0..10).map(|i| 100.0 + i as f64).collect();
        let b: Vec<f64> = (0..10).map(|i| 200.0 + i as f64).collect();
        let up = Better::Higher;
        assert_eq!(beats(&b, &a, up, F), Verdict::Reproduced);
        assert_eq!(beats(&a, &b, up, F), Verdict::Contradicted);
        assert_eq!(beats(&a, &b, up, Row::Departing), Verdict::NotReproduced);
        assert_eq!(beats(&a, &b, Better::Lower, F), Verdict::Reproduced);
        let c: Vec<f64> = (0..10).map(|i| 101.0 + i as f64).collect();
        assert_eq!(beats(&c, &a, up, F), Verdict::Partly);
        assert_eq!(beats(&a, &c, up, F), Verdict::NotReproduced);
        assert_eq!(beats(&b[..3], &a, up, F), Verdict::Partly);
        assert_eq!(does_not_beat(&a, &b, up, F), Verdict::Reproduced);
        assert_eq!(does_not_beat(&b, &a, up, F), Verdict::Contradicted);
        assert_eq!(does_not_beat(&c, &a, up, F), Verdict::Partly);
        // No difference within ±5: a and c differ by 1; a and b by 100.
        assert_eq!(no_difference(&a, &a, 5.0, F), Verdict::Reproduced);
        assert_eq!(no_difference(&a, &b, 5.0, F), Verdict::Contradicted);
        assert_eq!(no_difference(&a, &c, 0.5, F), Verdict::Partly);
        assert_eq!(no_difference(&a, &b[..2], 5.0, F), Verdict::NotReproduced);
        assert_eq!(pattern(true, 10), Verdict::Reproduced);
        assert_eq!(pattern(true, 2), Verdict::Partly);
        assert_eq!(pattern(false, 10), Verdict::NotReproduced);
        assert_eq!(pattern(true, 0), Verdict::NoData);
        assert_eq!(
            all(&[Verdict::Reproduced, Verdict::Partly]),
            Verdict::Partly
        );
        assert_eq!(
            all(&[Verdict::Contradicted, Verdict::Reproduced]),
            Verdict::Contradicted
        );
    }
}
