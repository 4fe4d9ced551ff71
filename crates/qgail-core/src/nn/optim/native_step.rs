//! The element loop of one [`Precision::Native`](super::Precision::Native) Adam step: one
//! variable's moments and value updated in the variable's own dtype, in one pass over its
//! elements.
//!
//! The native step was written as candle tensor arithmetic (kept below as [`reference`],
//! the oracle of the tests), about ten tensor ops per variable, each allocating its result
//! and recording a backward node. On the 64-unit networks of the GAIL presets those ops cost
//! more than their arithmetic. This loop performs, per element and in the same order, the
//! scalar operation each of those ops performs, so the result is the same bit for bit:
//!
//! - `t * a` is candle's `affine(a, 0)`: `x · ā + 0̄`, with `ā`, `0̄` the f64 constants
//!   rounded to the dtype (the `+ 0` turns −0 into +0, so it is kept);
//! - `t / a` is `affine(1/a, 0)`: the reciprocal taken in f64, then rounded;
//! - `t + a` is `affine(1, a)`: `x · 1 + ā`;
//! - `t.sqr()` is `x · x`, `t.sqrt()` the correctly rounded root, `a + b`, `a − b`, `a / b`
//!   element-wise, and `maximum(b)` is `if x < b̄ { b̄ } else { x }`.
//!
//! With g the (clipped) gradient, the expression is
//!
//! ```text
//! m ← m·β₁ + g·(1 − β₁)            v ← v·β₂ + g²·(1 − β₂)
//! u ← (m / bc₁) / (√(v / bc₂) + ε)  θ ← [θ·(1 − lr·wd)] − u·lr,  then max(θ, b)
//! ```
//!
//! (bc = 1 − βᵗ; the decay factor only when wd > 0, the bound only when set).

use candle_core::{DType, Result as CResult, Tensor, WithDType};

/// The constants of one step, as [`super::AdamConfig`] and the step count give them (f64).
#[derive(Clone, Copy, Debug)]
pub(super) struct StepConsts {
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    pub lr: f64,
    pub weight_decay: f64,
    pub lower_bound: Option<f64>,
    /// Bias corrections 1 − β₁ᵗ and 1 − β₂ᵗ.
    pub bc1: f64,
    pub bc2: f64,
}

/// The floating-point element types the loop runs in.
trait Float: WithDType + PartialOrd {
    fn sqrt(self) -> Self;
}

impl Float for f32 {
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
}

impl Float for f64 {
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
}

/// One step of one variable: the new (m, v, θ) from the gradient `g` and the old ones, all
/// of θ's shape and dtype. Other dtypes than f32/f64 take the tensor expression.
pub(super) fn step_var(
    g: &Tensor,
    m: &Tensor,
    v: &Tensor,
    theta: &Tensor,
    c: &StepConsts,
) -> CResult<(Tensor, Tensor, Tensor)> {
    match theta.dtype() {
        DType::F32 => typed::<f32>(g, m, v, theta, c),
        DType::F64 => typed::<f64>(g, m, v, theta, c),
        _ => reference(g, m, v, theta, c),
    }
}

fn flat<T: WithDType>(t: &Tensor) -> CResult<Vec<T>> {
    t.flatten_all()?.to_vec1::<T>()
}

fn typed<T: Float>(
    g: &Tensor,
    m: &Tensor,
    v: &Tensor,
    theta: &Tensor,
    c: &StepConsts,
) -> CResult<(Tensor, Tensor, Tensor)> {
    let k = T::from_f64;
    let zero = k(0.0);
    let (b1, omb1, b2, omb2) = (k(c.beta1), k(1.0 - c.beta1), k(c.beta2), k(1.0 - c.beta2));
    let (ibc1, ibc2, one, eps) = (k(1.0 / c.bc1), k(1.0 / c.bc2), k(1.0), k(c.eps));
    let (lr, decay) = (k(c.lr), k(1.0 - c.lr * c.weight_decay));
    let bound = c.lower_bound.map(k);
    let gs = flat::<T>(g)?;
    let mut ms = flat::<T>(m)?;
    let mut vs = flat::<T>(v)?;
    let mut th = flat::<T>(theta)?;
    for i in 0..th.len() {
        let g = gs[i];
        let mi = (ms[i] * b1 + zero) + (g * omb1 + zero);
        let vi = (vs[i] * b2 + zero) + ((g * g) * omb2 + zero);
        let num = mi * ibc1 + zero;
        let den = (vi * ibc2 + zero).sqrt() * one + eps;
        let u = num / den;
        let decayed = if c.weight_decay > 0.0 {
            th[i] * decay + zero
        } else {
            th[i]
        };
        let stepped = decayed - (u * lr + zero);
        let x = match bound {
            Some(b) if stepped < b => b,
            _ => stepped,
        };
        (ms[i], vs[i], th[i]) = (mi, vi, x);
    }
    let (shape, dev) = (theta.shape(), theta.device());
    Ok((
        Tensor::from_vec(ms, shape, dev)?,
        Tensor::from_vec(vs, shape, dev)?,
        Tensor::from_vec(th, shape, dev)?,
    ))
}

/// The step as candle tensor arithmetic: the definition the loop reproduces.
fn reference(
    g: &Tensor,
    m: &Tensor,
    v: &Tensor,
    theta: &Tensor,
    c: &StepConsts,
) -> CResult<(Tensor, Tensor, Tensor)> {
    // Detached: a gradient carries the backward graph it was computed in, and a moment
    // built from it would keep every step's graph alive in one chain.
    let m = ((m * c.beta1)? + (g * (1.0 - c.beta1))?)?.detach();
    let v = ((v * c.beta2)? + (g.sqr()? * (1.0 - c.beta2))?)?.detach();
    let update = ((&m / c.bc1)? / ((&v / c.bc2)?.sqrt()? + c.eps)?)?;
    let mut next = theta.clone();
    if c.weight_decay > 0.0 {
        next = (next * (1.0 - c.lr * c.weight_decay))?;
    }
    let mut next = (next - (update * c.lr)?)?;
    if let Some(b) = c.lower_bound {
        next = next.maximum(b)?;
    }
    Ok((m, v, next.detach()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn bits(t: &Tensor) -> Vec<u64> {
        let t = t.flatten_all().unwrap();
        match t.dtype() {
            DType::F32 => t
                .to_vec1::<f32>()
                .unwrap()
                .iter()
                .map(|x| x.to_bits() as u64)
                .collect(),
            _ => t
                .to_vec1::<f64>()
                .unwrap()
                .iter()
                .map(|x| x.to_bits())
                .collect(),
        }
    }

    /// Values spanning many magnitudes, with exact zeros and negative zeros.
    fn values(rng: &mut ChaCha8Rng, n: usize, dtype: DType) -> Tensor {
        let v: Vec<f64> = (0..n)
            .map(|_| match rng.random_range(0..10) {
                0 => 0.0,
                1 => -0.0,
                _ => {
                    let e = rng.random_range(-12.0..3.0f64);
                    let s = if rng.random::<bool>() { 1.0 } else { -1.0 };
                    s * 10f64.powf(e)
                }
            })
            .collect();
        Tensor::from_vec(v, (n / 4, 4), &Device::Cpu)
            .unwrap()
            .to_dtype(dtype)
            .unwrap()
    }

    #[test]
    fn the_loop_is_the_tensor_expression_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for dtype in [DType::F32, DType::F64] {
            for case in 0..200 {
                let t = 1 + case % 37;
                let (beta1, beta2) = (0.9, if case % 3 == 0 { 0.999 } else { 0.99 });
                let c = StepConsts {
                    beta1,
                    beta2,
                    eps: [1e-8, 1e-5, 1e-12][case % 3],
                    lr: [3e-4, 0.1, 1e-3, 0.01][case % 4],
                    weight_decay: if case % 5 == 0 { 0.01 } else { 0.0 },
                    lower_bound: (case % 7 == 0).then_some(-0.5),
                    bc1: 1.0 - f64::powi(beta1, t as i32),
                    bc2: 1.0 - f64::powi(beta2, t as i32),
                };
                let g = values(&mut rng, 64, dtype);
                // Second moments are never negative.
                let m = values(&mut rng, 64, dtype);
                let v = values(&mut rng, 64, dtype).abs().unwrap();
                let theta = values(&mut rng, 64, dtype);
                let fast = step_var(&g, &m, &v, &theta, &c).unwrap();
                let slow = reference(&g, &m, &v, &theta, &c).unwrap();
                for (a, b) in [(&fast.0, &slow.0), (&fast.1, &slow.1), (&fast.2, &slow.2)] {
                    assert_eq!(bits(a), bits(b), "{dtype:?} case {case}");
                    assert_eq!(a.shape(), b.shape());
                }
            }
        }
    }

    #[test]
    fn a_non_contiguous_gradient_is_read_in_logical_order() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let c = StepConsts {
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            lr: 0.01,
            weight_decay: 0.0,
            lower_bound: None,
            bc1: 0.1,
            bc2: 0.001,
        };
        let g = values(&mut rng, 64, DType::F32).t().unwrap();
        assert!(!g.is_contiguous());
        let m = values(&mut rng, 64, DType::F32)
            .t()
            .unwrap()
            .contiguous()
            .unwrap();
        let v = m.abs().unwrap();
        let theta = values(&mut rng, 64, DType::F32)
            .t()
            .unwrap()
            .contiguous()
            .unwrap();
        let fast = step_var(&g, &m, &v, &theta, &c).unwrap();
        let slow = reference(&g, &m, &v, &theta, &c).unwrap();
        assert_eq!(bits(&fast.2), bits(&slow.2));
    }
}
