//! Exponentials of the block upper-triangular generators `[[P, Q], [0, P]]` that
//! propagate `(∂ωx, x)`, and their rank-one Fréchet derivatives, computed blockwise.
//!
//! Same algorithm as [`super::expm`] (scaling and squaring, degree-11 Taylor, `‖X‖₁ ≤ 1/4`),
//! but every power of the generator stays block upper-triangular with equal diagonal
//! blocks, so a product costs 3 block products instead of 8, and a product with a full
//! matrix 6 instead of 8. For a qubit the blocks are 4×4 on the stack.

use nalgebra::{allocator::Allocator, DefaultAllocator, Dim, OMatrix, OVector};

const DEGREE: usize = 11;
const THETA: f64 = 0.25;

/// `[[p, q], [0, p]]`.
#[derive(Clone, Debug)]
pub struct Tri<D: Dim>
where
    DefaultAllocator: Allocator<D, D>,
{
    pub p: OMatrix<f64, D, D>,
    pub q: OMatrix<f64, D, D>,
}

/// A full 2×2 block matrix `[[a11, a12], [a21, a22]]`.
#[derive(Clone, Debug)]
pub struct Full<D: Dim>
where
    DefaultAllocator: Allocator<D, D>,
{
    pub a11: OMatrix<f64, D, D>,
    pub a12: OMatrix<f64, D, D>,
    pub a21: OMatrix<f64, D, D>,
    pub a22: OMatrix<f64, D, D>,
}

/// A vector split as `(top, bottom)` = `(∂x, x)`.
pub type Pair<D> = (OVector<f64, D>, OVector<f64, D>);

fn colsum<D: Dim>(m: &OMatrix<f64, D, D>, j: usize) -> f64
where
    DefaultAllocator: Allocator<D, D>,
{
    m.column(j).iter().map(|x| x.abs()).sum()
}

impl<D: Dim> Tri<D>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    fn squarings(&self) -> i32 {
        // Columns of the right half dominate: ‖[q; p]‖ column sums.
        let n = self.p.ncols();
        let norm = (0..n)
            .map(|j| colsum(&self.p, j) + colsum(&self.q, j))
            .fold(0.0, f64::max);
        if norm <= THETA {
            0
        } else {
            (norm / THETA).log2().ceil() as i32
        }
    }

    /// `M v`.
    pub fn mul_vec(&self, v: &Pair<D>) -> Pair<D> {
        let mut top = &self.p * &v.0;
        top.gemv(1.0, &self.q, &v.1, 1.0);
        (top, &self.p * &v.1)
    }

    /// `Mᵀ w`.
    pub fn tr_mul_vec(&self, w: &Pair<D>) -> Pair<D> {
        let top = self.p.tr_mul(&w.0);
        let mut bottom = self.q.tr_mul(&w.0);
        bottom.gemv_tr(1.0, &self.p, &w.1, 1.0);
        (top, bottom)
    }
}

fn add_identity<D: Dim>(m: &mut OMatrix<f64, D, D>)
where
    DefaultAllocator: Allocator<D, D>,
{
    for i in 0..m.nrows() {
        m[(i, i)] += 1.0;
    }
}

/// `exp(A)` for `A = [[p, q], [0, p]]`.
pub fn expm_tri<D: Dim>(a: &Tri<D>) -> Tri<D>
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    let (r, c) = a.p.shape_generic();
    let s = a.squarings();
    let scale = 0.5f64.powi(s);
    let (xp, xq) = (&a.p * scale, &a.q * scale);
    let mut tp = OMatrix::<f64, D, D>::identity_generic(r, c);
    let mut tq = OMatrix::<f64, D, D>::zeros_generic(r, c);
    let mut np = tq.clone();
    let mut nq = tq.clone();
    for k in (1..=DEGREE).rev() {
        let inv = 1.0 / k as f64;
        // X T = [[xp tp, xp tq + xq tp], [0, xp tp]].
        xp.mul_to(&tp, &mut np);
        np *= inv;
        add_identity(&mut np);
        xp.mul_to(&tq, &mut nq);
        nq.gemm(inv, &xq, &tp, inv);
        std::mem::swap(&mut tp, &mut np);
        std::mem::swap(&mut tq, &mut nq);
    }
    for _ in 0..s {
        tp.mul_to(&tq, &mut nq);
        nq.gemm(1.0, &tq, &tp, 1.0);
        tp.mul_to(&tp, &mut np);
        std::mem::swap(&mut tp, &mut np);
        std::mem::swap(&mut tq, &mut nq);
    }
    Tri { p: tp, q: tq }
}

/// `(exp(A), L(A, u wᵀ))` for `A = [[p, q], [0, p]]` and a rank-one direction.
pub fn expm_frechet_tri_rank1<D: Dim>(a: &Tri<D>, u: &Pair<D>, w: &Pair<D>) -> (Tri<D>, Full<D>)
where
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    let (r, c) = a.p.shape_generic();
    let s = a.squarings();
    let scale = 0.5f64.powi(s);
    let x = Tri {
        p: &a.p * scale,
        q: &a.q * scale,
    };
    let zero = OMatrix::<f64, D, D>::zeros_generic(r, c);
    let mut t = Tri {
        p: OMatrix::<f64, D, D>::identity_generic(r, c),
        q: zero.clone(),
    };
    let mut nt = t.clone();
    let mut d = Full {
        a11: zero.clone(),
        a12: zero.clone(),
        a21: zero.clone(),
        a22: zero.clone(),
    };
    let mut nd = d.clone();
    for k in (1..=DEGREE).rev() {
        let inv = 1.0 / k as f64;
        // dT ← (E T + X dT)/k with E T = scale · u (Tᵀ w)ᵀ.
        let z = t.tr_mul_vec(w);
        x.p.mul_to(&d.a11, &mut nd.a11);
        nd.a11.gemm(inv, &x.q, &d.a21, inv);
        nd.a11.ger(inv * scale, &u.0, &z.0, 1.0);
        x.p.mul_to(&d.a12, &mut nd.a12);
        nd.a12.gemm(inv, &x.q, &d.a22, inv);
        nd.a12.ger(inv * scale, &u.0, &z.1, 1.0);
        x.p.mul_to(&d.a21, &mut nd.a21);
        nd.a21 *= inv;
        nd.a21.ger(inv * scale, &u.1, &z.0, 1.0);
        x.p.mul_to(&d.a22, &mut nd.a22);
        nd.a22 *= inv;
        nd.a22.ger(inv * scale, &u.1, &z.1, 1.0);
        // T ← I + X T / k.
        x.p.mul_to(&t.p, &mut nt.p);
        nt.p *= inv;
        add_identity(&mut nt.p);
        x.p.mul_to(&t.q, &mut nt.q);
        nt.q.gemm(inv, &x.q, &t.p, inv);
        std::mem::swap(&mut t, &mut nt);
        std::mem::swap(&mut d, &mut nd);
    }
    for _ in 0..s {
        // dT ← T dT + dT T.
        t.p.mul_to(&d.a11, &mut nd.a11);
        nd.a11.gemm(1.0, &t.q, &d.a21, 1.0);
        nd.a11.gemm(1.0, &d.a11, &t.p, 1.0);
        t.p.mul_to(&d.a12, &mut nd.a12);
        nd.a12.gemm(1.0, &t.q, &d.a22, 1.0);
        nd.a12.gemm(1.0, &d.a11, &t.q, 1.0);
        nd.a12.gemm(1.0, &d.a12, &t.p, 1.0);
        t.p.mul_to(&d.a21, &mut nd.a21);
        nd.a21.gemm(1.0, &d.a21, &t.p, 1.0);
        t.p.mul_to(&d.a22, &mut nd.a22);
        nd.a22.gemm(1.0, &d.a21, &t.q, 1.0);
        nd.a22.gemm(1.0, &d.a22, &t.p, 1.0);
        // T ← T².
        t.p.mul_to(&t.q, &mut nt.q);
        nt.q.gemm(1.0, &t.q, &t.p, 1.0);
        t.p.mul_to(&t.p, &mut nt.p);
        std::mem::swap(&mut t, &mut nt);
        std::mem::swap(&mut d, &mut nd);
    }
    (t, d)
}

#[cfg(test)]
mod tests {
    use super::super::expm::{expm, expm_frechet};
    use super::*;
    use nalgebra::{DMatrix, DVector};

    fn assemble(t: &Tri<nalgebra::Dyn>) -> DMatrix<f64> {
        let n = t.p.nrows();
        let mut m = DMatrix::zeros(2 * n, 2 * n);
        m.view_mut((0, 0), (n, n)).copy_from(&t.p);
        m.view_mut((n, n), (n, n)).copy_from(&t.p);
        m.view_mut((0, n), (n, n)).copy_from(&t.q);
        m
    }

    #[test]
    fn blockwise_equals_dense() {
        let n = 4;
        let p = DMatrix::from_fn(n, n, |i, j| ((i * 5 + j * 3) % 7) as f64 * 0.4 - 1.2);
        let q = DMatrix::from_fn(n, n, |i, j| ((i + 2 * j) % 3) as f64 * 0.3 - 0.2);
        let a = Tri { p, q };
        let dense = assemble(&a);
        let e = expm_tri(&a);
        let want = expm(&dense);
        assert!((assemble(&e) - &want).abs().max() < 1e-13 * want.abs().max());
        let u = (
            DVector::from_fn(n, |i, _| i as f64 - 1.5),
            DVector::from_fn(n, |i, _| 0.3 * i as f64),
        );
        let w = (
            DVector::from_fn(n, |i, _| 1.0 - 0.2 * i as f64),
            DVector::from_fn(n, |i, _| (i as f64).sin()),
        );
        let uu = DVector::from_iterator(2 * n, u.0.iter().chain(u.1.iter()).copied());
        let ww = DVector::from_iterator(2 * n, w.0.iter().chain(w.1.iter()).copied());
        let (m, l) = expm_frechet_tri_rank1(&a, &u, &w);
        let (_, lw) = expm_frechet(&dense, &(&uu * ww.transpose()));
        assert!((assemble(&m) - &want).abs().max() < 1e-13 * want.abs().max());
        let scale = lw.abs().max();
        for (blk, (r0, c0)) in [
            (&l.a11, (0, 0)),
            (&l.a12, (0, n)),
            (&l.a21, (n, 0)),
            (&l.a22, (n, n)),
        ] {
            assert!((blk - lw.view((r0, c0), (n, n))).abs().max() < 1e-13 * scale);
        }
        let mv = m.mul_vec(&u);
        let dv = &want * &uu;
        assert!(
            (0..n).all(|i| (mv.0[i] - dv[i]).abs() < 1e-12 && (mv.1[i] - dv[n + i]).abs() < 1e-12)
        );
        let tv = m.tr_mul_vec(&w);
        let dt = want.tr_mul(&ww);
        assert!(
            (0..n).all(|i| (tv.0[i] - dt[i]).abs() < 1e-12 && (tv.1[i] - dt[n + i]).abs() < 1e-12)
        );
    }
}
