//! Real matrix exponential and its Fréchet derivative, by scaling and squaring of a
//! truncated Taylor series.
//!
//! Written generically over the nalgebra dimension `D` (fixed or `Dyn`); the sensor's
//! propagation uses the blockwise variant in [`super::block`], this dense one is the
//! general tool and the reference the block code is tested against. Accuracy: the series
//! is applied to `X = A / 2^s` with `‖X‖₁ ≤ 1/4` and degree 11, whose truncation error
//! `‖X‖^12 / 12!` is below 1.2e-16, i.e. at the level of double-precision rounding.
//! The same recursion differentiated gives the Fréchet derivative
//! `L(A, E) = ∫₀¹ e^{sA} E e^{(1-s)A} ds`, exact to the same precision (it equals the
//! upper-right block of `exp([[A, E], [0, A]])`).

use nalgebra::{allocator::Allocator, DefaultAllocator, Dim, OMatrix};

/// Taylor degree used on the scaled matrix.
const DEGREE: usize = 11;
/// Largest 1-norm of the scaled matrix.
const THETA: f64 = 0.25;

/// Number of squarings `s` such that `‖A‖₁ / 2^s ≤ THETA`.
fn squarings<D: Dim>(a: &OMatrix<f64, D, D>) -> i32
where
    DefaultAllocator: Allocator<D, D>,
{
    let norm = a
        .column_iter()
        .map(|c| c.iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    if norm <= THETA {
        0
    } else {
        (norm / THETA).log2().ceil() as i32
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

/// `exp(A)` for a real square matrix.
pub fn expm<D: Dim>(a: &OMatrix<f64, D, D>) -> OMatrix<f64, D, D>
where
    DefaultAllocator: Allocator<D, D>,
{
    let (r, c) = a.shape_generic();
    let s = squarings(a);
    let x = a * 0.5f64.powi(s);
    let mut t = OMatrix::<f64, D, D>::identity_generic(r, c);
    let mut tmp = OMatrix::<f64, D, D>::zeros_generic(r, c);
    // Horner: T_k = I + X T_{k+1} / k, T_{m+1} = I.
    for k in (1..=DEGREE).rev() {
        x.mul_to(&t, &mut tmp);
        tmp /= k as f64;
        add_identity(&mut tmp);
        std::mem::swap(&mut t, &mut tmp);
    }
    for _ in 0..s {
        t.mul_to(&t, &mut tmp);
        std::mem::swap(&mut t, &mut tmp);
    }
    t
}

/// `(exp(A), L(A, E))`: the exponential and its Fréchet derivative in direction `E`.
pub fn expm_frechet<D: Dim>(
    a: &OMatrix<f64, D, D>,
    e: &OMatrix<f64, D, D>,
) -> (OMatrix<f64, D, D>, OMatrix<f64, D, D>)
where
    DefaultAllocator: Allocator<D, D>,
{
    let (r, c) = a.shape_generic();
    let s = squarings(a);
    let scale = 0.5f64.powi(s);
    let x = a * scale;
    let ex = e * scale;
    let mut t = OMatrix::<f64, D, D>::identity_generic(r, c);
    let mut dt = OMatrix::<f64, D, D>::zeros_generic(r, c);
    let mut t_new = OMatrix::<f64, D, D>::zeros_generic(r, c);
    let mut dt_new = OMatrix::<f64, D, D>::zeros_generic(r, c);
    // T_k = I + X T_{k+1}/k  ⇒  dT_k = (E T_{k+1} + X dT_{k+1}) / k.
    for k in (1..=DEGREE).rev() {
        let inv = 1.0 / k as f64;
        ex.mul_to(&t, &mut dt_new);
        dt_new.gemm(inv, &x, &dt, inv);
        x.mul_to(&t, &mut t_new);
        t_new *= inv;
        add_identity(&mut t_new);
        std::mem::swap(&mut t, &mut t_new);
        std::mem::swap(&mut dt, &mut dt_new);
    }
    // Squaring: e^{2X} = (e^X)², L(2X, 2E) = e^X L(X,E) + L(X,E) e^X.
    for _ in 0..s {
        t.mul_to(&dt, &mut dt_new);
        dt_new.gemm(1.0, &dt, &t, 1.0);
        t.mul_to(&t, &mut t_new);
        std::mem::swap(&mut t, &mut t_new);
        std::mem::swap(&mut dt, &mut dt_new);
    }
    (t, dt)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, Matrix2, SMatrix};

    #[test]
    fn rotation_generator() {
        // exp([[0, -θ], [θ, 0]]) is the rotation by θ.
        let th = 2.7;
        let a = Matrix2::new(0.0, -th, th, 0.0);
        let e = expm(&a);
        let want = Matrix2::new(th.cos(), -th.sin(), th.sin(), th.cos());
        assert!((e - want).abs().max() < 1e-14);
    }

    #[test]
    fn matches_nalgebra_and_block_formula() {
        let a = DMatrix::from_fn(4, 4, |i, j| ((i * 7 + j * 3) % 5) as f64 * 0.6 - 1.1);
        let e = DMatrix::from_fn(4, 4, |i, j| ((i + 2 * j) % 3) as f64 - 0.8);
        let reference = a.clone().exp();
        let ours = expm(&a);
        assert!((&ours - &reference).abs().max() < 1e-12 * reference.abs().max());
        // Fréchet derivative = upper-right block of exp([[A, E], [0, A]]).
        let mut big = DMatrix::zeros(8, 8);
        big.view_mut((0, 0), (4, 4)).copy_from(&a);
        big.view_mut((4, 4), (4, 4)).copy_from(&a);
        big.view_mut((0, 4), (4, 4)).copy_from(&e);
        let big_exp = big.exp();
        let (ea, l) = expm_frechet(&a, &e);
        assert!((&ea - &reference).abs().max() < 1e-12 * reference.abs().max());
        let want = big_exp.view((0, 4), (4, 4)).into_owned();
        assert!((&l - &want).abs().max() < 1e-11 * want.abs().max());
        // Fixed-size path agrees with the dynamic one.
        let fa = SMatrix::<f64, 4, 4>::from_fn(|i, j| a[(i, j)]);
        let fe = SMatrix::<f64, 4, 4>::from_fn(|i, j| e[(i, j)]);
        let (_, fl) = expm_frechet(&fa, &fe);
        assert!((0..16).all(|k| (fl[k] - l[k]).abs() < 1e-13 * want.abs().max()));
    }
}
