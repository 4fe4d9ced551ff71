//! The tanh activation of the hidden layers as one candle op with a vectorised kernel.
//!
//! candle evaluates `Tensor::tanh` element by element through the C library's scalar `tanhf`,
//! which was the largest single cost of a training run (the 64-unit hidden layers of the
//! value network, the discriminator and the classical policy). [`tanh`] computes the same
//! function in a loop the compiler turns into SIMD code, and its backward pass in one fused
//! loop.
//!
//! **Kernel** (f32, with fused multiply-adds). For `a = min(|x|, 10)` (`tanh` rounds to 1 in
//! f32 beyond ≈ 9.01), with `m = expm1(−2a)`,
//!
//! ```text
//! tanh(a) = (1 − e^{−2a}) / (1 + e^{−2a}) = −m / (2 + m),     tanh(x) = sign(x) · tanh(a),
//! ```
//!
//! which has no cancellation for any `a ≥ 0` (`m ∈ (−1, 0]`). `y = −2a` is reduced as
//! `y = k·ln 2 + r` with `k = ⌈y / ln 2⌉` (two-part ln 2), so `r ∈ (−ln 2, 0]`, and
//!
//! ```text
//! expm1(y) = 2ᵏ·expm1(r) + (2ᵏ − 1),
//! ```
//!
//! where both terms have the same sign (no cancellation; for `k = 0` it is `expm1(r)` itself,
//! exact near 0). `expm1(r)` is its Taylor series to `r¹⁰/10!` (truncation < ln 2¹¹/11! < 6·10⁻¹⁰
//! relative, below f32's 6·10⁻⁸). `2ᵏ` is built from the exponent bits, so the loop has no
//! branch and no float-to-int conversion: it vectorises, 16 lanes with AVX-512.
//!
//! Error: at most 3 ulp from the correctly rounded `tanh` (the f64 reference
//! [`tanh_reference`]), measured over every 7th positive f32 below 11 (the unit tests check
//! every 97th, their negatives and random inputs); about 5 % of results differ from the
//! correctly rounded one. NaN stays NaN and ±∞ gives ±1.
//!
//! The multiply-adds are written as `mul_add`, which is one rounding on every machine (the
//! FMA instruction where the CPU has it, the C library's exact `fmaf` otherwise), so the
//! AVX-512, AVX2 and portable builds give the same bits.
//!
//! **Backward.** `∂tanh(x)/∂x = 1 − tanh²(x)`, evaluated from the op's output `y` as
//! `g · (1 − y·y)` in f32: the same roundings as candle's own tanh backward
//! (`g · (y² − 1)` subtracted from zero), so only the forward values differ from candle's.

use candle_core::{CpuStorage, CustomOp1, CustomOp2, Layout, Result as CResult, Shape, Tensor};

/// `tanh(x)` element-wise, with a fused backward pass (see the module docs).
pub fn tanh(x: &Tensor) -> CResult<Tensor> {
    if x.dtype() != candle_core::DType::F32 || !x.device().is_cpu() {
        return x.tanh();
    }
    // A strided input (a transpose) is copied first; the kernel reads one contiguous slice.
    x.contiguous()?.apply_op1(TanhOp)
}

/// tanh of one f32 (the oracle of the kernel's tests is [`tanh_reference`]).
#[inline(always)]
fn tanh_one(x: f32) -> f32 {
    let mut a = x.abs();
    if a > 10.0 {
        a = 10.0;
    }
    let y = -2.0 * a;
    // y = k ln 2 + r with k = ⌈y / ln 2⌉: the shifter puts the rounded value into the low
    // mantissa bits of t.
    const SHIFTER: f32 = 12_582_912.0; // 1.5 · 2²³
    const LN2_HI: f32 = 0.693_145_75; // ln 2 to 16 significant bits (k · LN2_HI is exact)
    const LN2_LO: f32 = 1.428_606_8e-6; // ln 2 − LN2_HI
    let t = (y * std::f32::consts::LOG2_E + 0.5) + SHIFTER;
    let k = t - SHIFTER;
    let r = k.mul_add(-LN2_LO, k.mul_add(-LN2_HI, y));
    // expm1(r) by its Taylor series to r¹⁰/10! (Horner form).
    let mut p: f32 = 1.0 / 3_628_800.0;
    for c in [
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
    ] {
        p = p.mul_add(r, c);
    }
    p *= r;
    // expm1(y) = 2ᵏ·expm1(r) + (2ᵏ − 1); 2ᵏ from the exponent bits.
    let two_k = f32::from_bits(t.to_bits().wrapping_add(127) << 23);
    let m = two_k.mul_add(p, two_k - 1.0);
    (-m / (2.0 + m)).copysign(x)
}

/// The portable loop; the AVX2 and AVX-512 copies below are the same code compiled for wider
/// registers (the same operations in the same order, so the same bits).
#[inline(always)]
fn tanh_generic(x: &mut [f32]) {
    for v in x.iter_mut() {
        *v = tanh_one(*v);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn tanh_avx2(x: &mut [f32]) {
    tanh_generic(x)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn tanh_avx512(x: &mut [f32]) {
    tanh_generic(x)
}

/// `x[i] ← tanh(x[i])` (the kernel of [`tanh`]).
pub fn tanh_in_place(x: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    {
        let fma = std::is_x86_feature_detected!("fma");
        if fma && std::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F and FMA (checked just above).
            unsafe { tanh_avx512(x) };
            return;
        }
        if fma && std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above).
            unsafe { tanh_avx2(x) };
            return;
        }
    }
    tanh_generic(x)
}

/// `g[i] · (1 − y[i]²)`: the gradient through tanh from its output `y` (also the fused
/// layer's).
pub(super) fn tanh_grad(y: &[f32], g: &[f32]) -> Vec<f32> {
    y.iter().zip(g).map(|(&y, &g)| g * (1.0 - y * y)).collect()
}

/// The plain reference: tanh in f64 from the standard library, rounded to f32.
pub fn tanh_reference(x: f32) -> f32 {
    (x as f64).tanh() as f32
}

/// The contiguous f32 data of a CPU storage (`what` names the argument in the error); shared
/// with the fused layer's op.
pub(super) fn f32_data<'a>(
    storage: &'a CpuStorage,
    layout: &Layout,
    what: &str,
) -> CResult<&'a [f32]> {
    match (storage, layout.contiguous_offsets()) {
        (CpuStorage::F32(v), Some((start, end))) => Ok(&v[start..end]),
        _ => candle_core::bail!("qgail: {what} must be a contiguous f32 tensor"),
    }
}

struct TanhOp;

impl CustomOp1 for TanhOp {
    fn name(&self) -> &'static str {
        "qgail-tanh"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> CResult<(CpuStorage, Shape)> {
        let shape = layout.shape().clone();
        let x = f32_data(storage, layout, "tanh input")?;
        let mut out = x.to_vec();
        tanh_in_place(&mut out);
        Ok((CpuStorage::F32(out), shape))
    }

    fn bwd(&self, _arg: &Tensor, res: &Tensor, grad_res: &Tensor) -> CResult<Option<Tensor>> {
        let res = res.contiguous()?;
        let grad = grad_res.contiguous()?;
        Ok(Some(res.apply_op2_no_bwd(&grad, &TanhGradOp)?))
    }
}

/// `g · (1 − y²)` of two same-shaped f32 tensors (the backward of [`TanhOp`]).
struct TanhGradOp;

impl CustomOp2 for TanhGradOp {
    fn name(&self) -> &'static str {
        "qgail-tanh-grad"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> CResult<(CpuStorage, Shape)> {
        if l1.shape() != l2.shape() {
            candle_core::bail!("qgail-tanh-grad: output and gradient shapes differ");
        }
        let (y, g) = (
            f32_data(s1, l1, "tanh output")?,
            f32_data(s2, l2, "tanh gradient")?,
        );
        let out = tanh_grad(y, g);
        Ok((CpuStorage::F32(out), l1.shape().clone()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::rng;
    use candle_core::{Device, Var};
    use rand::Rng as _;

    /// Distance in units in the last place between two finite f32 of the same sign.
    fn ulps(a: f32, b: f32) -> u32 {
        if a == b {
            return 0;
        }
        assert_eq!(a.is_sign_negative(), b.is_sign_negative(), "{a} vs {b}");
        a.to_bits().abs_diff(b.to_bits())
    }

    #[test]
    fn within_three_ulp_of_the_reference() {
        // Every 97th positive f32 below 11 (beyond, both are 1), their negatives, random inputs.
        let mut xs: Vec<f32> = (0..0x4130_0000u32)
            .step_by(97)
            .map(f32::from_bits)
            .collect();
        let neg: Vec<f32> = xs.iter().step_by(5).map(|x| -x).collect();
        xs.extend(neg);
        let mut r = rng(7);
        xs.extend((0..200_000).map(|_| r.random_range(-30.0f32..30.0)));
        xs.extend([
            9.0,
            9.1,
            10.0,
            20.0,
            1e30,
            f32::MAX,
            f32::MIN_POSITIVE,
            1e-45,
        ]);
        let mut out = xs.clone();
        tanh_in_place(&mut out);
        let (mut worst, mut off) = (0, 0usize);
        for (&x, &y) in xs.iter().zip(&out) {
            let u = ulps(y, tanh_reference(x));
            assert!(
                u <= 3,
                "tanh({x:e}) = {y:e}, reference {:e}",
                tanh_reference(x)
            );
            worst = worst.max(u);
            off += usize::from(u > 0);
        }
        assert!(worst <= 3);
        assert!(off * 10 < xs.len(), "{off} of {} differ", xs.len());
    }

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        let xs: Vec<f32> = (-500_000..500_000).map(|i| i as f32 * 3.7e-5).collect();
        let mut portable = xs.clone();
        tanh_generic(&mut portable);
        #[cfg(target_arch = "x86_64")]
        {
            let fma = std::is_x86_feature_detected!("fma");
            if fma && std::is_x86_feature_detected!("avx2") {
                let mut v = xs.clone();
                // SAFETY: AVX2 and FMA are available (checked just above).
                unsafe { tanh_avx2(&mut v) };
                assert_eq!(v, portable);
            }
            if fma && std::is_x86_feature_detected!("avx512f") {
                let mut v = xs.clone();
                // SAFETY: AVX-512F and FMA are available (checked just above).
                unsafe { tanh_avx512(&mut v) };
                assert_eq!(v, portable);
            }
        }
    }

    #[test]
    fn special_values() {
        let xs = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 0.0, -0.0];
        let mut out = xs;
        tanh_in_place(&mut out);
        assert!(out[0].is_nan());
        assert_eq!(out[1], 1.0);
        assert_eq!(out[2], -1.0);
        assert_eq!(out[3].to_bits(), 0f32.to_bits());
        assert_eq!(out[4].to_bits(), (-0f32).to_bits());
    }

    #[test]
    fn op_matches_candle_tanh_forward_and_backward() -> anyhow::Result<()> {
        let dev = Device::Cpu;
        let mut r = rng(3);
        let data: Vec<f32> = (0..6 * 70).map(|_| r.random_range(-4.0..4.0)).collect();
        let x = Var::from_tensor(&Tensor::from_vec(data, (6, 70), &dev)?)?;
        let w = Tensor::from_vec(
            (0..6 * 70).map(|i| (i as f32 * 0.37).sin()).collect(),
            (6, 70),
            &dev,
        )?;
        let ours = tanh(x.as_tensor())?;
        let theirs = x.as_tensor().tanh()?;
        let (a, b) = (
            ours.flatten_all()?.to_vec1::<f32>()?,
            theirs.flatten_all()?.to_vec1::<f32>()?,
        );
        for (p, q) in a.iter().zip(&b) {
            // Both are within a few ulp of the correctly rounded value.
            assert!(ulps(*p, *q) <= 5, "{p} vs {q}");
        }
        // Backward: the same formula as candle's, from each op's own forward values.
        let ga = ours.mul(&w)?.sum_all()?.backward()?;
        let gb = theirs.mul(&w)?.sum_all()?.backward()?;
        let ga = ga
            .get(x.as_tensor())
            .unwrap()
            .flatten_all()?
            .to_vec1::<f32>()?;
        let gb = gb
            .get(x.as_tensor())
            .unwrap()
            .flatten_all()?
            .to_vec1::<f32>()?;
        let wv = w.flatten_all()?.to_vec1::<f32>()?;
        for i in 0..a.len() {
            assert_eq!(ga[i], wv[i] * (1.0 - a[i] * a[i]));
            assert_eq!(gb[i], wv[i] * (1.0 - b[i] * b[i]));
        }
        // A strided input (a transpose) gives the same values.
        let t = tanh(&x.as_tensor().t()?)?
            .t()?
            .flatten_all()?
            .to_vec1::<f32>()?;
        assert_eq!(t, a);
        Ok(())
    }
}
