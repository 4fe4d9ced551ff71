//! The chamfer distance between two point sets (the `expert-states` selection's score,
//! `select.rs`), by exact nearest-neighbour queries on a k-d tree, and its plain double
//! loop, [`chamfer_reference`], the oracle of its tests.
//!
//! **Why the tree gives the reference's number bit for bit.** The reference takes, for each
//! query x, the minimum over every point p of the computed `dist2(x, p)`, the squared
//! differences summed in coordinate order. The tree computes `dist2` with the same
//! expression and only skips a subtree when a lower bound of its points' computed
//! distances exceeds the best distance found so far. Take first the split's axis term
//! alone, `(x_a − s)²`, as that bound: it skips nothing the minimum could take:
//! - every point p of the far side lies at least as far from x along axis a as the split
//!   does, and rounding is monotone, so its computed axis term `(x_a − p_a)²` is at least
//!   `(x_a − s)²`;
//! - every term of `dist2` is ≥ 0, and adding a non-negative number never rounds below
//!   either addend, so p's computed distance is at least its computed axis term.
//!
//! The same argument holds for the bound the search actually uses, the cell's offsets summed
//! over every axis: descending into the far side of a split on axis a sets that axis'
//! offset to the computed `(x_a − s)²`; every point of the far cell has a computed term
//! at least its axis' offset on each axis (0 where x lies within the cell's range), and
//! rounded addition is monotone in each addend, so the offsets summed in coordinate order
//! never exceed the point's computed `dist2`. A cell is skipped only when that sum is
//! strictly greater than the best distance so far.
//!
//! So the minimum is taken over the same computed values as the double loop (a minimum
//! does not depend on the order it is taken in), and NaN never prunes (`NaN > best` is
//! false) and is never the minimum, as in the reference's `f64::min`.
//!
//! **Warm start.** Each query starts from the computed distance to the previous query's
//! nearest point instead of +∞ (an episode's states follow each other closely, so that
//! bound is already tight and prunes most of the tree). It is the computed `dist2` of a
//! point of the set, so the minimum is still taken over the same values; a NaN start (a
//! query with a NaN coordinate) is replaced by +∞, as the reference's `f64::min` would
//! never return it. The sum over the queries keeps their order.

/// Chamfer distance: the mean Euclidean distance from each point of `a` to its nearest
/// point of `b`, plus the same from `b` to `a`. Zero only when the two sets coincide; the
/// first term grows when the policy goes where the expert never was, the second when it
/// never goes where the expert went (a MountainCar policy that never leaves the valley).
pub fn chamfer(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    let one_way = |from: &[Vec<f64>], to: &[Vec<f64>]| {
        let to = KdTree::new(to);
        let mut hint = None;
        from.iter()
            .map(|p| {
                let (d, i) = to.nearest_from(p, hint);
                hint = i.or(hint);
                d
            })
            .sum::<f64>()
            / from.len() as f64
    };
    one_way(a, b) + one_way(b, a)
}

/// The plain form of [`chamfer`], the oracle of its tests.
pub fn chamfer_reference(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    let nearest = |p: &Vec<f64>, set: &[Vec<f64>]| {
        set.iter()
            .map(|q| p.iter().zip(q).map(|(x, y)| (x - y) * (x - y)).sum::<f64>())
            .fold(f64::INFINITY, f64::min)
            .sqrt()
    };
    let one_way = |from: &[Vec<f64>], to: &[Vec<f64>]| {
        from.iter().map(|p| nearest(p, to)).sum::<f64>() / from.len() as f64
    };
    one_way(a, b) + one_way(b, a)
}

/// The squared Euclidean distance, summed over the coordinates in order (the expression of
/// [`chamfer_reference`]).
#[inline]
fn dist2(p: &[f64], q: &[f64]) -> f64 {
    p.iter().zip(q).map(|(x, y)| (x - y) * (x - y)).sum::<f64>()
}

/// Ranges at most this long are scanned instead of split.
const LEAF: usize = 8;

/// A k-d tree in one array: the subtree of a range `lo..hi` longer than [`LEAF`] has its
/// split point at `mid = (lo + hi) / 2`, the points before it no greater and those after it
/// no less along `axes[mid]` (the range's widest coordinate).
struct KdTree {
    d: usize,
    /// The points, `d` coordinates each, in tree order.
    flat: Vec<f64>,
    axes: Vec<usize>,
}

impl KdTree {
    fn new(points: &[Vec<f64>]) -> Self {
        let d = points.first().map_or(0, Vec::len);
        let mut order: Vec<&Vec<f64>> = points.iter().collect();
        let mut axes = vec![0; points.len()];
        if d > 0 {
            build(&mut order, &mut axes);
        }
        Self {
            d,
            flat: order.iter().flat_map(|p| p.iter().copied()).collect(),
            axes,
        }
    }

    fn point(&self, i: usize) -> &[f64] {
        &self.flat[i * self.d..(i + 1) * self.d]
    }

    /// The Euclidean distance from `x` to its nearest point of the set (`inf` when empty)
    /// and that point's index in tree order, the search starting from the distance to the
    /// point `hint` (see the module docs: the result does not depend on it).
    fn nearest_from(&self, x: &[f64], hint: Option<usize>) -> (f64, Option<usize>) {
        let n = self.axes.len();
        if self.d == 0 {
            // Zero-dimensional points: every distance is the empty sum.
            return if n > 0 {
                (dist2(x, &[]).sqrt(), Some(0))
            } else {
                (f64::INFINITY, None)
            };
        }
        let mut best = Best {
            d2: f64::INFINITY,
            at: None,
        };
        if let Some(h) = hint.filter(|&h| h < n) {
            let dd = dist2(x, self.point(h));
            if !dd.is_nan() {
                best = Best {
                    d2: dd,
                    at: Some(h),
                };
            }
        }
        let mut off = vec![0.0; self.d];
        self.search(0, n, x, &mut best, &mut off);
        (best.d2.sqrt(), best.at)
    }

    /// Search `lo..hi`, a cell of the tree: `off[i]` is the computed squared distance from
    /// `x` to the cell along axis `i` (0 where `x` lies within the cell's range of axis i).
    fn search(&self, lo: usize, hi: usize, x: &[f64], best: &mut Best, off: &mut [f64]) {
        if hi - lo <= LEAF {
            for i in lo..hi {
                best.offer(dist2(x, self.point(i)), i);
            }
            return;
        }
        let mid = (lo + hi) / 2;
        let a = self.axes[mid];
        let s = self.point(mid)[a];
        best.offer(dist2(x, self.point(mid)), mid);
        let t = x[a] - s;
        let (near, far) = if x[a] < s {
            ((lo, mid), (mid + 1, hi))
        } else {
            ((mid + 1, hi), (lo, mid))
        };
        self.search(near.0, near.1, x, best, off);
        // The far cell lies beyond the split along axis a: its offset there is t².
        let kept = off[a];
        off[a] = t * t;
        let bound = off.iter().sum::<f64>();
        // NaN never prunes (best.d2 is never NaN).
        if bound <= best.d2 || bound.is_nan() || t.is_nan() {
            self.search(far.0, far.1, x, best, off);
        }
        off[a] = kept;
    }
}

/// The smallest squared distance found so far and the point that has it.
struct Best {
    d2: f64,
    at: Option<usize>,
}

impl Best {
    #[inline]
    fn offer(&mut self, dd: f64, i: usize) {
        if dd < self.d2 {
            self.d2 = dd;
            self.at = Some(i);
        }
    }
}

/// Arrange `pts` in tree order, with each split's axis in `axes` at its index.
fn build(pts: &mut [&Vec<f64>], axes: &mut [usize]) {
    let n = pts.len();
    if n <= LEAF {
        return;
    }
    let d = pts[0].len();
    let spread = |j: usize| {
        let (lo, hi) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), q| {
                (l.min(q[j]), h.max(q[j]))
            });
        hi - lo
    };
    // The widest axis prunes the most (any axis gives the same result).
    let a = (0..d)
        .max_by(|&i, &j| spread(i).total_cmp(&spread(j)))
        .unwrap_or(0);
    let mid = n / 2;
    pts.select_nth_unstable_by(mid, |p, q| p[a].total_cmp(&q[a]));
    axes[mid] = a;
    let (left, rest) = pts.split_at_mut(mid);
    let (la, ra) = axes.split_at_mut(mid);
    build(left, la);
    build(&mut rest[1..], &mut ra[1..]);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chamfer_is_its_reference_bit_for_bit() {
        let mut r = crate::rng::rng(11);
        use rand::Rng as _;
        for (n, m, d) in [
            (1, 1, 2),
            (37, 1500, 4),
            (700, 9, 6),
            (1100, 1030, 2),
            (300, 400, 1),
            (2048, 2048, 4),
            (5, 0, 3),
        ] {
            let mut pts = |k: usize| -> Vec<Vec<f64>> {
                (0..k)
                    .map(|_| (0..d).map(|_| r.random_range(-3.0..3.0)).collect())
                    .collect()
            };
            let (a, mut b) = (pts(n), pts(m));
            assert_eq!(
                chamfer(&a, &b).to_bits(),
                chamfer_reference(&a, &b).to_bits()
            );
            if m == 0 {
                continue;
            }
            // Ties along a split axis, duplicates, a NaN coordinate and a far outlier.
            for q in b.iter_mut().step_by(3) {
                q[0] = 0.5;
            }
            b.push(b[0].clone());
            if m > 2 {
                b[1][d - 1] = f64::NAN;
                b[2][0] = 1e6;
            }
            assert_eq!(
                chamfer(&a, &b).to_bits(),
                chamfer_reference(&a, &b).to_bits()
            );
            // Clustered points: many equal coordinates, queries far from every point.
            let c: Vec<Vec<f64>> = (0..m)
                .map(|i| (0..d).map(|j| ((i * (j + 3)) % 5) as f64).collect())
                .collect();
            assert_eq!(
                chamfer(&a, &c).to_bits(),
                chamfer_reference(&a, &c).to_bits()
            );
        }
    }

    /// Episodes: random walks, points close to the ones before them.
    #[test]
    fn chamfer_of_random_walks_is_its_reference_bit_for_bit() {
        use rand::Rng as _;
        let mut r = crate::rng::rng(12);
        let mut walk = |n: usize, d: usize, step: f64| -> Vec<Vec<f64>> {
            let mut x = vec![0.0; d];
            (0..n)
                .map(|i| {
                    if i % 200 == 0 {
                        x.iter_mut().for_each(|v| *v = r.random_range(-1.0..1.0));
                    }
                    x.iter_mut().for_each(|v| *v += r.random_range(-step..step));
                    x.clone()
                })
                .collect()
        };
        for (n, m, d, step) in [
            (2000, 2048, 4, 0.05),
            (900, 1500, 6, 0.3),
            (500, 700, 2, 1e-3),
        ] {
            let (a, b) = (walk(n, d, step), walk(m, d, step));
            assert_eq!(
                chamfer(&a, &b).to_bits(),
                chamfer_reference(&a, &b).to_bits()
            );
        }
    }

    /// The warm start changes the work, never the answer: every hint gives the bits of the
    /// cold search, NaN queries included.
    #[test]
    fn nearest_does_not_depend_on_the_hint() {
        use rand::Rng as _;
        let mut r = crate::rng::rng(13);
        let pts: Vec<Vec<f64>> = (0..600)
            .map(|_| (0..3).map(|_| r.random_range(-2.0..2.0)).collect())
            .collect();
        let tree = KdTree::new(&pts);
        for q in 0..200 {
            let mut x: Vec<f64> = (0..3).map(|_| r.random_range(-3.0..3.0)).collect();
            if q % 50 == 0 {
                x[1] = f64::NAN;
            }
            let (cold, _) = tree.nearest_from(&x, None);
            for hint in [0, 17, 599, 600, 10_000] {
                let (warm, _) = tree.nearest_from(&x, Some(hint));
                assert_eq!(warm.to_bits(), cold.to_bits(), "query {q}, hint {hint}");
            }
        }
    }

    #[test]
    fn chamfer_distance_known_values() {
        let p = |x: f64, y: f64| vec![x, y];
        // Identical sets: 0. {(0,0)} vs {(3,4)}: 5 each way.
        assert_eq!(
            chamfer(&[p(0., 0.), p(1., 0.)], &[p(1., 0.), p(0., 0.)]),
            0.0
        );
        assert_eq!(chamfer(&[p(0., 0.)], &[p(3., 4.)]), 10.0);
        // A subset that covers only part of the other: 0 one way, (0 + 1)/2 the other.
        assert_eq!(chamfer(&[p(0., 0.)], &[p(0., 0.), p(1., 0.)]), 0.5);
    }
}
