//! A small L-BFGS minimiser with a strong-Wolfe line search (Nocedal & Wright,
//! algorithms 7.4, 3.5 and 3.6). Used by GRAPE; any smooth `f: ℝⁿ → ℝ` with gradient.

/// Options of [`minimize`].
#[derive(Clone, Debug)]
pub struct LbfgsOptions {
    /// Number of stored curvature pairs.
    pub memory: usize,
    /// Maximum number of iterations.
    pub max_iter: usize,
    /// Stop when `‖∇f‖∞ ≤ gtol`.
    pub gtol: f64,
    /// Stop when an iteration lowers `f` by less than `ftol · max(1, |f|)`.
    pub ftol: f64,
}

impl Default for LbfgsOptions {
    fn default() -> Self {
        Self {
            memory: 10,
            max_iter: 300,
            gtol: 1e-8,
            ftol: 1e-13,
        }
    }
}

/// Why the iteration stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    Gradient,
    FunctionChange,
    MaxIter,
    LineSearch,
}

/// Result of [`minimize`].
#[derive(Clone, Debug)]
pub struct LbfgsReport {
    pub x: Vec<f64>,
    pub f: f64,
    pub iterations: usize,
    pub evaluations: usize,
    pub stop: Stop,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

struct Point {
    alpha: f64,
    f: f64,
    dphi: f64,
    g: Vec<f64>,
}

struct Search<'a, F: FnMut(&[f64], &mut [f64]) -> f64> {
    fg: &'a mut F,
    x: &'a [f64],
    d: &'a [f64],
    f0: f64,
    dphi0: f64,
    evals: usize,
}

const C1: f64 = 1e-4;
const C2: f64 = 0.9;

impl<F: FnMut(&[f64], &mut [f64]) -> f64> Search<'_, F> {
    fn eval(&mut self, alpha: f64) -> Point {
        let xa: Vec<f64> = self
            .x
            .iter()
            .zip(self.d)
            .map(|(x, d)| x + alpha * d)
            .collect();
        let mut g = vec![0.0; xa.len()];
        let f = (self.fg)(&xa, &mut g);
        self.evals += 1;
        let dphi = dot(&g, self.d);
        Point { alpha, f, dphi, g }
    }

    fn armijo_fails(&self, p: &Point) -> bool {
        !p.f.is_finite() || p.f > self.f0 + C1 * p.alpha * self.dphi0
    }

    fn curvature_holds(&self, p: &Point) -> bool {
        p.dphi.abs() <= -C2 * self.dphi0
    }

    /// Algorithm 3.5: bracket a strong-Wolfe step.
    fn run(&mut self, alpha0: f64) -> Option<Point> {
        let mut prev = Point {
            alpha: 0.0,
            f: self.f0,
            dphi: self.dphi0,
            g: Vec::new(),
        };
        let mut alpha = alpha0;
        for i in 0..40 {
            let p = self.eval(alpha);
            if self.armijo_fails(&p) || (i > 0 && p.f >= prev.f) {
                return self.zoom(prev, p);
            }
            if self.curvature_holds(&p) {
                return Some(p);
            }
            if p.dphi >= 0.0 {
                return self.zoom(p, prev);
            }
            alpha *= 2.0;
            prev = p;
        }
        Some(prev).filter(|p| p.alpha > 0.0)
    }

    /// Algorithm 3.6 with safeguarded cubic interpolation.
    fn zoom(&mut self, mut lo: Point, mut hi: Point) -> Option<Point> {
        for _ in 0..40 {
            let (a, b) = (lo.alpha.min(hi.alpha), lo.alpha.max(hi.alpha));
            let width = b - a;
            if width <= 1e-16 * b.max(1.0) {
                break;
            }
            let mut alpha = cubic_min(&lo, &hi).unwrap_or(0.5 * (a + b));
            if !(alpha > a + 0.1 * width && alpha < b - 0.1 * width) {
                alpha = 0.5 * (a + b);
            }
            let p = self.eval(alpha);
            if self.armijo_fails(&p) || p.f >= lo.f {
                hi = p;
            } else {
                if self.curvature_holds(&p) {
                    return Some(p);
                }
                if p.dphi * (hi.alpha - lo.alpha) >= 0.0 {
                    hi = lo;
                }
                lo = p;
            }
        }
        // Accept the best sufficient-decrease point found, if any.
        if lo.alpha > 0.0 && lo.f < self.f0 {
            Some(lo)
        } else {
            None
        }
    }
}

/// Minimiser of the cubic interpolating `(α, f, f')` at two points.
fn cubic_min(p: &Point, q: &Point) -> Option<f64> {
    let d1 = p.dphi + q.dphi - 3.0 * (p.f - q.f) / (p.alpha - q.alpha);
    let disc = d1 * d1 - p.dphi * q.dphi;
    if disc.is_nan() || disc < 0.0 {
        return None;
    }
    let d2 = (q.alpha - p.alpha).signum() * disc.sqrt();
    let denom = q.dphi - p.dphi + 2.0 * d2;
    if denom == 0.0 {
        return None;
    }
    let x = q.alpha - (q.alpha - p.alpha) * (q.dphi + d2 - d1) / denom;
    x.is_finite().then_some(x)
}

/// Minimise `f` from `x0`; `fg(x, g)` returns `f(x)` and writes `∇f(x)` into `g`.
pub fn minimize<F>(mut fg: F, x0: Vec<f64>, opts: &LbfgsOptions) -> LbfgsReport
where
    F: FnMut(&[f64], &mut [f64]) -> f64,
{
    let n = x0.len();
    let mut x = x0;
    let mut g = vec![0.0; n];
    let mut f = fg(&x, &mut g);
    let mut evals = 1;
    let mut s_hist: Vec<Vec<f64>> = Vec::new();
    let mut y_hist: Vec<Vec<f64>> = Vec::new();
    let mut stop = Stop::MaxIter;
    let mut iterations = 0;
    let mut retried = false;
    while iterations < opts.max_iter {
        if g.iter().fold(0.0f64, |m, v| m.max(v.abs())) <= opts.gtol {
            stop = Stop::Gradient;
            break;
        }
        // Two-loop recursion: d = −H g.
        let mut q = g.clone();
        let mut alphas = vec![0.0; s_hist.len()];
        for i in (0..s_hist.len()).rev() {
            let rho = 1.0 / dot(&y_hist[i], &s_hist[i]);
            alphas[i] = rho * dot(&s_hist[i], &q);
            q.iter_mut()
                .zip(&y_hist[i])
                .for_each(|(qv, yv)| *qv -= alphas[i] * yv);
        }
        let gamma = match (s_hist.last(), y_hist.last()) {
            (Some(s), Some(y)) => dot(s, y) / dot(y, y),
            _ => 1.0 / g.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1.0),
        };
        q.iter_mut().for_each(|v| *v *= gamma);
        for i in 0..s_hist.len() {
            let rho = 1.0 / dot(&y_hist[i], &s_hist[i]);
            let beta = rho * dot(&y_hist[i], &q);
            q.iter_mut()
                .zip(&s_hist[i])
                .for_each(|(qv, sv)| *qv += (alphas[i] - beta) * sv);
        }
        let d: Vec<f64> = q.iter().map(|v| -v).collect();
        let dphi0 = dot(&g, &d);
        if dphi0.is_nan() || dphi0 >= 0.0 {
            // Not a descent direction: restart from steepest descent.
            s_hist.clear();
            y_hist.clear();
            if retried {
                stop = Stop::LineSearch;
                break;
            }
            retried = true;
            continue;
        }
        let mut search = Search {
            fg: &mut fg,
            x: &x,
            d: &d,
            f0: f,
            dphi0,
            evals: 0,
        };
        let found = search.run(1.0);
        evals += search.evals;
        let Some(p) = found else {
            if retried || s_hist.is_empty() {
                stop = Stop::LineSearch;
                break;
            }
            s_hist.clear();
            y_hist.clear();
            retried = true;
            continue;
        };
        retried = false;
        iterations += 1;
        let s: Vec<f64> = d.iter().map(|v| p.alpha * v).collect();
        let y: Vec<f64> = p.g.iter().zip(&g).map(|(a, b)| a - b).collect();
        x.iter_mut().zip(&s).for_each(|(xv, sv)| *xv += sv);
        let decrease = f - p.f;
        f = p.f;
        g = p.g;
        if dot(&s, &y) > 1e-12 * dot(&y, &y).sqrt() * dot(&s, &s).sqrt() {
            if s_hist.len() == opts.memory {
                s_hist.remove(0);
                y_hist.remove(0);
            }
            s_hist.push(s);
            y_hist.push(y);
        }
        if decrease <= opts.ftol * f.abs().max(1.0) {
            stop = Stop::FunctionChange;
            break;
        }
    }
    LbfgsReport {
        x,
        f,
        iterations,
        evaluations: evals,
        stop,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rosenbrock() {
        let fg = |x: &[f64], g: &mut [f64]| {
            let (a, b) = (x[0], x[1]);
            g[0] = -2.0 * (1.0 - a) - 400.0 * a * (b - a * a);
            g[1] = 200.0 * (b - a * a);
            (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2)
        };
        let r = minimize(fg, vec![-1.2, 1.0], &LbfgsOptions::default());
        assert!(
            (r.x[0] - 1.0).abs() < 1e-6 && (r.x[1] - 1.0).abs() < 1e-6,
            "{r:?}"
        );
        assert!(r.iterations < 100);
    }
}
