//! Lindblad dynamics (eq 25, 30–31) in a real representation, with the exact
//! ω-derivative of the state.
//!
//! A d×d density matrix is written `ρ = Σ_a x_a B_a` in an orthonormal basis of Hermitian
//! matrices (`tr(B_a B_b) = δ_ab`, `B_0 = I/√d`, generalised Gell-Mann otherwise; for a
//! qubit `B = (I, σ1, σ2, σ3)/√2`). Every Hermiticity-preserving superoperator is then
//! a real d²×d² matrix. The pair `(∂ω x, x)` obeys the linear system
//! `d/dt [∂x; x] = [[L, ∂ωL], [0, L]] [∂x; x]`, so one step of length Δt with
//! piecewise-constant controls is the exact exponential of that 2d²×2d² block
//! generator (see `notes.md`). No first-order approximation of ∂ωρ is made.

use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use super::SensorError;

/// Complex d×d matrix.
pub type CMat = DMatrix<Complex64>;

const I: Complex64 = Complex64::new(0.0, 1.0);

/// Orthonormal Hermitian basis of d×d matrices.
#[derive(Clone, Debug)]
pub struct HermitianBasis {
    d: usize,
    mats: Vec<CMat>,
}

impl HermitianBasis {
    /// `I/√d` followed by the generalised Gell-Mann matrices normalised to `tr(B²) = 1`.
    pub fn new(d: usize) -> Self {
        let mut mats = Vec::with_capacity(d * d);
        mats.push(CMat::identity(d, d) / Complex64::from((d as f64).sqrt()));
        let s = std::f64::consts::FRAC_1_SQRT_2;
        for j in 0..d {
            for k in j + 1..d {
                let mut sym = CMat::zeros(d, d);
                sym[(j, k)] = s.into();
                sym[(k, j)] = s.into();
                let mut anti = CMat::zeros(d, d);
                anti[(j, k)] = -I * s;
                anti[(k, j)] = I * s;
                mats.push(sym);
                mats.push(anti);
            }
        }
        for l in 1..d {
            let norm = 1.0 / ((l * (l + 1)) as f64).sqrt();
            let mut m = CMat::zeros(d, d);
            for i in 0..l {
                m[(i, i)] = norm.into();
            }
            m[(l, l)] = (-(l as f64) * norm).into();
            mats.push(m);
        }
        // For d = 2 this is (I, σ1, σ2, σ3)/√2.
        Self { d, mats }
    }

    /// Hilbert-space dimension d.
    pub fn d(&self) -> usize {
        self.d
    }

    /// Number of real coordinates, d².
    pub fn len(&self) -> usize {
        self.mats.len()
    }

    /// Always false (d ≥ 1).
    pub fn is_empty(&self) -> bool {
        self.mats.is_empty()
    }

    /// The basis matrices.
    pub fn mats(&self) -> &[CMat] {
        &self.mats
    }

    /// Real coordinates `x_a = tr(B_a X)` of a Hermitian matrix.
    pub fn to_real(&self, x: &CMat) -> DVector<f64> {
        DVector::from_iterator(self.len(), self.mats.iter().map(|b| trace_prod(b, x).re))
    }

    /// Hermitian matrix `Σ_a x_a B_a` from real coordinates.
    pub fn from_real(&self, x: &[f64]) -> CMat {
        let mut m = CMat::zeros(self.d, self.d);
        for (b, &c) in self.mats.iter().zip(x) {
            m += b * Complex64::from(c);
        }
        m
    }

    /// Real matrix `S_ab = tr(B_a f(B_b))` of a Hermiticity-preserving superoperator `f`.
    pub fn superop(&self, f: impl Fn(&CMat) -> CMat) -> DMatrix<f64> {
        let n = self.len();
        let images: Vec<CMat> = self.mats.iter().map(&f).collect();
        DMatrix::from_fn(n, n, |a, b| trace_prod(&self.mats[a], &images[b]).re)
    }
}

/// `tr(A B)` without forming the product.
pub fn trace_prod(a: &CMat, b: &CMat) -> Complex64 {
    let mut s = Complex64::new(0.0, 0.0);
    for i in 0..a.nrows() {
        for j in 0..a.ncols() {
            s += a[(i, j)] * b[(j, i)];
        }
    }
    s
}

/// One Lindblad jump `rate · (A ρ A† − ½{A†A, ρ})` (eq 30).
#[derive(Clone, Debug)]
pub struct Jump {
    pub rate: f64,
    pub op: CMat,
}

/// A controlled open system: `H(t) = H0(ω) + Σ_j μ_j(t) H_j` (eq 26) with jumps (eq 30).
#[derive(Clone, Debug)]
pub struct LindbladModel {
    /// Free Hamiltonian `H0(ω0)` at the true parameter value.
    pub h0: CMat,
    /// `∂ω H0`, the generator of the parameter (σ3/2 for the paper's sensor).
    pub dh0: CMat,
    /// Control Hamiltonians `H_j`.
    pub controls: Vec<CMat>,
    /// Dissipators.
    pub jumps: Vec<Jump>,
}

/// Real superoperators of a [`LindbladModel`].
#[derive(Clone, Debug)]
pub struct Superops {
    /// Drift `L0 = −i[H0, ·] + Σ dissipators`.
    pub drift: DMatrix<f64>,
    /// `∂ω L = −i[∂ω H0, ·]`.
    pub domega: DMatrix<f64>,
    /// `−i[H_j, ·]` for each control.
    pub controls: Vec<DMatrix<f64>>,
}

fn is_hermitian(m: &CMat) -> bool {
    let scale = m.iter().map(|z| z.norm()).fold(1.0, f64::max);
    (m - m.adjoint()).iter().all(|z| z.norm() <= 1e-12 * scale)
}

impl LindbladModel {
    /// Hilbert-space dimension.
    pub fn dim(&self) -> usize {
        self.h0.nrows()
    }

    /// Check shapes, Hermiticity, finite entries and non-negative rates.
    pub fn validate(&self) -> Result<(), SensorError> {
        let d = self.dim();
        let bad = |field: &str, reason: String| SensorError::InvalidModel {
            field: field.to_string(),
            reason,
        };
        let check = |field: &str, m: &CMat, herm: bool| -> Result<(), SensorError> {
            if m.nrows() != d || m.ncols() != d {
                return Err(bad(
                    field,
                    format!("must be {d}×{d}, is {}×{}", m.nrows(), m.ncols()),
                ));
            }
            if m.iter().any(|z| !z.re.is_finite() || !z.im.is_finite()) {
                return Err(bad(field, "has a non-finite entry".into()));
            }
            if herm && !is_hermitian(m) {
                return Err(bad(field, "must be Hermitian".into()));
            }
            Ok(())
        };
        if d == 0 {
            return Err(bad("h0", "must be at least 1×1".into()));
        }
        check("h0", &self.h0, true)?;
        check("dh0", &self.dh0, true)?;
        for (j, h) in self.controls.iter().enumerate() {
            check(&format!("controls[{j}]"), h, true)?;
        }
        for (j, jump) in self.jumps.iter().enumerate() {
            check(&format!("jumps[{j}].op"), &jump.op, false)?;
            if !(jump.rate.is_finite() && jump.rate >= 0.0) {
                return Err(bad(
                    &format!("jumps[{j}].rate"),
                    format!("must be ≥ 0, is {}", jump.rate),
                ));
            }
        }
        Ok(())
    }

    /// The real superoperators in `basis`.
    pub fn superops(&self, basis: &HermitianBasis) -> Superops {
        let comm = |h: &CMat| {
            let h = h.clone();
            move |x: &CMat| (&h * x - x * &h) * (-I)
        };
        let mut drift = basis.superop(comm(&self.h0));
        add_dissipator(&mut drift, &self.jumps, basis);
        Superops {
            drift,
            domega: basis.superop(comm(&self.dh0)),
            controls: self
                .controls
                .iter()
                .map(|h| basis.superop(comm(h)))
                .collect(),
        }
    }
}

/// Add the real superoperator of the dissipators `Σ_j rate_j (A_j ρ A_j† − ½{A_j†A_j, ρ})`
/// (eq 30) to `out`, one jump after the other. Linear in the rates, so with the rates
/// replaced by their derivatives `∂rate_j/∂η` it is the exact `∂L/∂η` of a noise strength η
/// ([`super::mp`]).
pub fn add_dissipator(out: &mut DMatrix<f64>, jumps: &[Jump], basis: &HermitianBasis) {
    for jump in jumps {
        let a = jump.op.clone();
        let ad = a.adjoint();
        let ada = &ad * &a;
        let rate = Complex64::from(jump.rate);
        *out +=
            basis.superop(|x| (&a * x * &ad - (&ada * x + x * &ada) * Complex64::from(0.5)) * rate);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_is_orthonormal_and_hermitian() {
        for d in 1..=4 {
            let b = HermitianBasis::new(d);
            assert_eq!(b.len(), d * d);
            for (i, bi) in b.mats().iter().enumerate() {
                assert!(is_hermitian(bi));
                for (j, bj) in b.mats().iter().enumerate() {
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!((trace_prod(bi, bj) - want).norm() < 1e-14);
                }
            }
            let x: Vec<f64> = (0..d * d).map(|k| k as f64 * 0.3 - 0.5).collect();
            let back = b.to_real(&b.from_real(&x));
            assert!(back.iter().zip(&x).all(|(a, b)| (a - b).abs() < 1e-14));
        }
    }
}
