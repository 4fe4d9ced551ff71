//! Running statistics of a Monte-Carlo estimate of **h** = (⟨O_1⟩, …, ⟨O_K⟩).
//!
//! Samples z_s (one K-vector per shot, or per trajectory without shots) come in
//! independent *clusters* c (a trajectory and the shots drawn from it; a single shot of a
//! density matrix is a cluster of one). The estimate is the mean z̄ over all N samples and
//! its standard error the cluster-robust one (`notes.md`):
//!
//! Var(z̄) ≈ T/(T−1) · Σ_c (C_c − m_c z̄)² / N², with C_c the sum and m_c the number of
//! samples in cluster c, T the number of clusters. With clusters of one it is s²/N.
//!
//! Partial statistics merge pairwise (Chan et al.'s update of a mean and a sum of squared
//! deviations), which is exact when every sample is equal (a zero error, not rounding
//! noise), and chunks merged in a fixed order give results that do not depend on the
//! thread count. Per component: z̄ (weights m_c), and the m_c²-weighted mean a and sum of
//! squares S of the cluster means μ_c = C_c/m_c; then
//! Σ_c (C_c − m_c z̄)² = Σ_c m_c² (μ_c − z̄)² = S + W (a − z̄)², W = Σ_c m_c².

/// Running sums over clusters, per component of **h**.
#[derive(Clone, Debug)]
pub(crate) struct Stats {
    n: f64,
    w: f64,
    clusters: u64,
    zbar: Vec<f64>,
    a: Vec<f64>,
    s: Vec<f64>,
}

impl Stats {
    pub(crate) fn new(k: usize) -> Self {
        Self {
            n: 0.0,
            w: 0.0,
            clusters: 0,
            zbar: vec![0.0; k],
            a: vec![0.0; k],
            s: vec![0.0; k],
        }
    }

    /// Add one cluster: `sum` = C_c (the sum of its samples), `m` ≥ 1 samples.
    pub(crate) fn add_cluster(&mut self, sum: &[f64], m: u64) {
        let m = m as f64;
        let mu: Vec<f64> = sum.iter().map(|c| c / m).collect();
        let k = mu.len();
        self.merge(&Stats {
            n: m,
            w: m * m,
            clusters: 1,
            zbar: mu.clone(),
            a: mu,
            s: vec![0.0; k],
        });
    }

    /// Add the statistics of another, disjoint set of clusters.
    pub(crate) fn merge(&mut self, o: &Stats) {
        if o.clusters == 0 {
            return;
        }
        let (n, w) = (self.n + o.n, self.w + o.w);
        for j in 0..self.zbar.len() {
            self.zbar[j] += (o.zbar[j] - self.zbar[j]) * (o.n / n);
            let d = o.a[j] - self.a[j];
            self.a[j] += d * (o.w / w);
            self.s[j] += o.s[j] + d * d * (self.w * o.w / w);
        }
        self.n = n;
        self.w = w;
        self.clusters += o.clusters;
    }

    /// Write the mean into `mean` and its standard error into `err` (+∞ with fewer than
    /// two clusters: no spread can be seen).
    pub(crate) fn finish(&self, mean: &mut [f64], err: &mut [f64]) {
        let t = self.clusters as f64;
        for j in 0..self.zbar.len() {
            mean[j] = self.zbar[j];
            err[j] = if self.clusters < 2 {
                f64::INFINITY
            } else {
                let d = self.a[j] - self.zbar[j];
                let ss = self.s[j] + self.w * d * d;
                (t / (t - 1.0) * ss).sqrt() / self.n
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn singleton_clusters_give_the_sample_standard_error() {
        let z = [0.3, -1.0, 0.8, 0.1, 0.5];
        let mut s = Stats::new(1);
        for v in z {
            s.add_cluster(&[v], 1);
        }
        let (mut m, mut e) = ([0.0], [0.0]);
        s.finish(&mut m, &mut e);
        let mean = z.iter().sum::<f64>() / 5.0;
        let var = z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 4.0;
        assert!((m[0] - mean).abs() < 1e-15);
        assert!((e[0] - (var / 5.0).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn clusters_of_equal_size_act_as_their_means() {
        // Two samples per cluster: the error is that of the cluster means, s_c²/T.
        let clusters = [[0.2, 0.4], [1.0, 0.0], [-0.6, -0.2]];
        let mut s = Stats::new(1);
        let mut merged = Stats::new(1);
        for (i, c) in clusters.iter().enumerate() {
            let target = if i == 0 { &mut s } else { &mut merged };
            target.add_cluster(&[c[0] + c[1]], 2);
        }
        s.merge(&merged);
        let (mut m, mut e) = ([0.0], [0.0]);
        s.finish(&mut m, &mut e);
        let means: Vec<f64> = clusters.iter().map(|c| (c[0] + c[1]) / 2.0).collect();
        let mm = means.iter().sum::<f64>() / 3.0;
        let var = means.iter().map(|v| (v - mm).powi(2)).sum::<f64>() / 2.0;
        assert!((m[0] - mm).abs() < 1e-15);
        assert!((e[0] - (var / 3.0).sqrt()).abs() < 1e-15);
        let mut one = Stats::new(1);
        one.add_cluster(&[0.5], 1);
        one.finish(&mut m, &mut e);
        assert_eq!(e[0], f64::INFINITY);
        // Equal samples give exactly zero error, whatever the merge order.
        let (mut x, mut y) = (Stats::new(1), Stats::new(1));
        for i in 0..7 {
            let target = if i % 3 == 0 { &mut x } else { &mut y };
            target.add_cluster(&[0.3], 3);
        }
        x.merge(&y);
        x.finish(&mut m, &mut e);
        assert_eq!((m[0], e[0]), (0.3 / 3.0, 0.0));
    }
}
