//! Statistics over seeds, as rliable recommends ("Deep RL at the Edge of the Statistical
//! Precipice", Agarwal et al. 2021): the mean ± standard deviation the paper plots, and the
//! interquartile mean (IQM) with a 95 % bootstrap confidence interval. With one task per
//! claim the stratified bootstrap is the plain one over that task's seeds.

use rand::Rng;

/// Arithmetic mean (NaN for no values).
pub fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// Sample standard deviation (n − 1; 0 for a single value).
pub fn std(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return 0.0;
    }
    let m = mean(x);
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (x.len() - 1) as f64).sqrt()
}

/// Interquartile mean: the mean of the middle half of the sorted values, with the boundary
/// values weighted fractionally so every n works (rliable's `scipy.stats.trim_mean(x, 0.25)`
/// keeps whole values; the fractional form agrees with it when 4 divides n).
pub fn iqm(x: &[f64]) -> f64 {
    let mut v: Vec<f64> = x.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    if v.is_empty() {
        return f64::NAN;
    }
    let (lo, hi) = (0.25 * n, 0.75 * n);
    let mut sum = 0.0;
    for (i, &val) in v.iter().enumerate() {
        let (a, b) = (i as f64, i as f64 + 1.0);
        let w = (b.min(hi) - a.max(lo)).max(0.0);
        sum += w * val;
    }
    sum / (hi - lo)
}

/// The `q`-quantile of `x` with linear interpolation between order statistics (numpy's
/// default, `np.quantile(x, q)`); NaN for no values.
pub fn quantile(x: &[f64], q: f64) -> f64 {
    let mut v: Vec<f64> = x.iter().copied().filter(|v| !v.is_nan()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let h = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (i, f) = (h.floor() as usize, h - h.floor());
    if i + 1 < v.len() {
        v[i] + f * (v[i + 1] - v[i])
    } else {
        v[i]
    }
}

/// The median of the values of `x` that are not NaN.
pub fn median(x: &[f64]) -> f64 {
    quantile(x, 0.5)
}

/// The interquartile range: the 0.75 quantile minus the 0.25 quantile.
pub fn iqr(x: &[f64]) -> f64 {
    quantile(x, 0.75) - quantile(x, 0.25)
}

/// A point estimate with its 95 % bootstrap confidence interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    pub value: f64,
    pub lo: f64,
    pub hi: f64,
}

/// The IQM of `x` and the 2.5 / 97.5 percentiles of the IQMs of `resamples` bootstrap
/// resamples (seeded, so a study's table is reproducible).
pub fn iqm_ci(x: &[f64], resamples: usize, seed: u64) -> Estimate {
    let value = iqm(x);
    if x.len() < 2 {
        return Estimate {
            value,
            lo: value,
            hi: value,
        };
    }
    let mut rng = qgail_core::rng::rng(seed);
    let stats: Vec<f64> = (0..resamples).map(|_| resampled_iqm(x, &mut rng)).collect();
    central_95(value, stats)
}

/// The IQM of one bootstrap resample of `x` (as many draws with replacement as values).
fn resampled_iqm(x: &[f64], rng: &mut impl Rng) -> f64 {
    let s: Vec<f64> = (0..x.len())
        .map(|_| x[rng.random_range(0..x.len())])
        .collect();
    iqm(&s)
}

/// `value` with the 2.5 / 97.5 percentiles of the bootstrap statistics `stats`.
fn central_95(value: f64, mut stats: Vec<f64>) -> Estimate {
    stats.sort_by(f64::total_cmp);
    let at = |q: f64| stats[((q * (stats.len() - 1) as f64).round() as usize).min(stats.len() - 1)];
    Estimate {
        value,
        lo: at(0.025),
        hi: at(0.975),
    }
}

/// The difference of IQMs, IQM(a) − IQM(b), with the 2.5 / 97.5 percentiles of the
/// differences over `resamples` bootstrap resamples, each arm resampled from its own seeds
/// (the two arms are independent runs; seeded).
pub fn iqm_diff_ci(a: &[f64], b: &[f64], resamples: usize, seed: u64) -> Estimate {
    let value = iqm(a) - iqm(b);
    if a.len() < 2 && b.len() < 2 {
        return Estimate {
            value,
            lo: value,
            hi: value,
        };
    }
    let mut rng = qgail_core::rng::rng(seed);
    let stats: Vec<f64> = (0..resamples)
        .map(|_| resampled_iqm(a, &mut rng) - resampled_iqm(b, &mut rng))
        .collect();
    central_95(value, stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iqm_trims_a_quarter_each_side() {
        // n = 8: the middle four of 1..8 are 3, 4, 5, 6.
        let x: Vec<f64> = (1..=8).map(f64::from).collect();
        assert_eq!(iqm(&x), 4.5);
        // An outlier does not move it.
        let mut y = x.clone();
        y[7] = 1e9;
        assert_eq!(iqm(&y), 4.5);
        // n = 10 (the reporting seeds): 2.5 values trimmed each side, weights ½ on the 3rd and 8th.
        let z: Vec<f64> = (1..=10).map(f64::from).collect();
        assert!((iqm(&z) - 5.5).abs() < 1e-12);
        let w = [0.0, 0.0, 1.0, 2.0, 2.0, 3.0, 9.0, 9.0, 9.0, 9.0];
        // Middle 5 of the sorted values: ½·1 + 2 + 2 + 3 + 9 + ½·9 → / 5.
        assert!((iqm(&w) - (0.5 + 2.0 + 2.0 + 3.0 + 9.0 + 4.5) / 5.0).abs() < 1e-12);
    }

    #[test]
    fn quantiles_interpolate_as_numpy_does() {
        // np.quantile([1, 2, 3, 4], [0.25, 0.5, 0.75]) == [1.75, 2.5, 3.25]
        let x = [4.0, 1.0, 3.0, 2.0];
        assert_eq!(quantile(&x, 0.25), 1.75);
        assert_eq!(median(&x), 2.5);
        assert_eq!(iqr(&x), 1.5);
        assert_eq!(median(&[f64::NAN, 5.0]), 5.0);
        assert!(median(&[]).is_nan());
    }

    #[test]
    fn mean_std_and_a_bootstrap_interval_that_holds_the_estimate() {
        assert_eq!(mean(&[1.0, 2.0, 3.0]), 2.0);
        assert_eq!(std(&[1.0, 2.0, 3.0]), 1.0);
        assert_eq!(std(&[5.0]), 0.0);
        let x: Vec<f64> = (0..10).map(|i| (i as f64 * 1.7).sin()).collect();
        let e = iqm_ci(&x, 2000, 0);
        assert!(e.lo <= e.value && e.value <= e.hi && e.lo < e.hi, "{e:?}");
        assert_eq!(iqm_ci(&x, 2000, 0), e, "seeded");
        let c = iqm_ci(&[3.0; 10], 500, 1);
        assert_eq!((c.lo, c.value, c.hi), (3.0, 3.0, 3.0));
        let y: Vec<f64> = x.iter().map(|v| v + 10.0).collect();
        let d = iqm_diff_ci(&y, &x, 2000, 0);
        assert!(
            (d.value - 10.0).abs() < 1e-12 && d.lo < 10.0 && d.hi > 10.0 && d.lo > 8.0,
            "{d:?}"
        );
        assert_eq!(iqm_diff_ci(&y, &x, 2000, 0), d, "seeded");
    }
}
