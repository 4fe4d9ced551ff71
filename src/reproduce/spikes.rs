//! Gradient spikes and the return drops after them, the statistic behind appendix D's claim
//! that anomalies in the entangling and λ gradients precede return drops (figures D2–D3; the
//! row of `results.md` is made in `claims_d`).

use super::stats::mean;

/// A gradient spike: an iteration whose maximum step norm in the group exceeds this factor
/// times the median of the previous [`SPIKE_WINDOW`] iterations' maxima.
pub const SPIKE_FACTOR: f64 = 5.0;
pub const SPIKE_WINDOW: usize = 10;
/// A return drop: within [`DROP_WITHIN`] iterations after iteration i, the training return
/// falls below its mean over iterations i−4 … i by more than this fraction of the run's
/// range (the largest minus the first iteration's training return).
pub const DROP_FRACTION: f64 = 0.25;
pub const DROP_WITHIN: usize = 10;

/// What [`spikes_and_drops`] counts over one or more runs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpikeStats {
    /// Iterations that could be judged (a full window before, [`DROP_WITHIN`] after).
    pub iterations: usize,
    pub spikes: usize,
    /// Spikes followed by a drop.
    pub spikes_then_drop: usize,
    /// Iterations without a spike followed by a drop (the base rate's numerator).
    pub calm_then_drop: usize,
}

impl SpikeStats {
    pub fn add(&mut self, o: SpikeStats) {
        self.iterations += o.iterations;
        self.spikes += o.spikes;
        self.spikes_then_drop += o.spikes_then_drop;
        self.calm_then_drop += o.calm_then_drop;
    }
    /// P(drop after a spike) and P(drop otherwise).
    pub fn rates(&self) -> (f64, f64) {
        let calm = self.iterations - self.spikes;
        (
            self.spikes_then_drop as f64 / self.spikes.max(1) as f64,
            self.calm_then_drop as f64 / calm.max(1) as f64,
        )
    }
}

fn median(x: &[f64]) -> f64 {
    let mut v = x.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Spikes in any of `grads` (per-iteration maxima, one series per group, indexed by
/// iteration − 1) and drops of `ret` (training return per iteration) after them.
pub fn spikes_and_drops(ret: &[f64], grads: &[Vec<f64>]) -> SpikeStats {
    let mut s = SpikeStats::default();
    let n = ret.len();
    if n < SPIKE_WINDOW + DROP_WITHIN + 1 {
        return s;
    }
    let top = ret.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let range = (top - ret[0]).abs().max(1e-12);
    for i in SPIKE_WINDOW..n - DROP_WITHIN {
        let spike = grads.iter().any(|g| {
            g.len() == n && g[i] > SPIKE_FACTOR * median(&g[i - SPIKE_WINDOW..i]).max(1e-12)
        });
        let before = mean(&ret[i.saturating_sub(4)..=i]);
        let after = ret[i + 1..=i + DROP_WITHIN]
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let drop = after < before - DROP_FRACTION * range;
        s.iterations += 1;
        if spike {
            s.spikes += 1;
            s.spikes_then_drop += drop as usize;
        } else {
            s.calm_then_drop += drop as usize;
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spike_before_a_drop_counts_and_a_calm_run_has_none() {
        // Return climbs to 100, holds, and collapses to 0 three iterations after a spike at 30.
        let ret: Vec<f64> = (0..60)
            .map(|i| {
                if i < 20 {
                    i as f64 * 5.0
                } else if i < 33 {
                    100.0
                } else {
                    0.0
                }
            })
            .collect();
        let mut g = vec![1.0; 60];
        g[30] = 50.0;
        let s = spikes_and_drops(&ret, &[g.clone()]);
        assert_eq!((s.spikes, s.spikes_then_drop), (1, 1), "{s:?}");
        assert!(
            s.calm_then_drop > 0,
            "the iterations just before the fall see it too"
        );
        let (ps, pc) = s.rates();
        assert!(ps > pc, "{ps} {pc}");
        let calm = spikes_and_drops(&vec![5.0; 60], &[vec![1.0; 60]]);
        assert_eq!(
            (calm.spikes, calm.spikes_then_drop, calm.calm_then_drop),
            (0, 0, 0)
        );
        assert_eq!(
            spikes_and_drops(&ret[..15], &[g[..15].to_vec()]).iterations,
            0
        );
    }
}
