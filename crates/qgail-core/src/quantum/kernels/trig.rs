//! A fast `sin_cos` for the per-sample encoding angles (the hot loop evaluates two per
//! encoding gate and sample). Cody–Waite reduction by π/2 with a three-part constant,
//! then the Cephes minimax polynomials on [−π/4, π/4]; agrees with `f64::sin_cos` to a
//! few ulp (unit test below). Arguments with |x| > 1e5 or non-finite fall back to std.

#![allow(clippy::excessive_precision)] // the published constants, digit for digit

const PIO2_1: f64 = 1.570_796_251_296_997_070_31;
const PIO2_2: f64 = 7.549_789_415_861_596_353_36e-8;
const PIO2_3: f64 = 5.390_302_858_158_119_052_90e-15;
const SIN: [f64; 6] = [
    1.589_623_015_765_465_680_60e-10,
    -2.505_074_776_285_780_728_66e-8,
    2.755_731_362_138_572_452_13e-6,
    -1.984_126_982_958_953_859_96e-4,
    8.333_333_333_322_118_588_78e-3,
    -1.666_666_666_666_663_072_95e-1,
];
const COS: [f64; 6] = [
    -1.135_853_652_138_768_173_00e-11,
    2.087_570_084_197_473_167_78e-9,
    -2.755_731_417_929_673_881_12e-7,
    2.480_158_728_885_170_453_48e-5,
    -1.388_888_888_887_305_641_16e-3,
    4.166_666_666_666_659_292_18e-2,
];

#[inline(always)]
fn poly(c: &[f64; 6], z: f64) -> f64 {
    ((((c[0] * z + c[1]) * z + c[2]) * z + c[3]) * z + c[4]) * z + c[5]
}

/// `(sin x, cos x)`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() > 1e5 {
        return x.sin_cos();
    }
    kernel(x)
}

/// Round-to-nearest by the 1.5·2⁵² trick: the low mantissa bits then hold k mod 2⁵².
const MAGIC: f64 = 6_755_399_441_055_744.0;

/// The reduction and polynomials without the range check (|x| ≤ 1e5).
#[inline(always)]
pub fn kernel(x: f64) -> (f64, f64) {
    let t = x * std::f64::consts::FRAC_2_PI + MAGIC;
    let q = t.to_bits() & 3;
    let k = t - MAGIC;
    let r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
    let z = r * r;
    let s = r + r * z * poly(&SIN, z);
    let c = 1.0 - 0.5 * z + z * z * poly(&COS, z);
    let (a, b) = if q & 1 == 1 { (c, s) } else { (s, c) };
    let sin = if q & 2 == 2 { -a } else { a };
    let cos = if (q + 1) & 2 == 2 { -b } else { b };
    (sin, cos)
}

/// `(sin, cos)` of every lane; lanes with |x| > 1e5 or non-finite use std.
#[inline(always)]
pub fn sin_cos_lanes<const W: usize>(x: &[f64; W]) -> ([f64; W], [f64; W]) {
    let (mut s, mut c) = ([0.0; W], [0.0; W]);
    let mut ok = true;
    for l in 0..W {
        ok &= x[l].abs() <= 1e5;
        let (a, b) = kernel(x[l]);
        s[l] = a;
        c[l] = b;
    }
    if !ok {
        for l in 0..W {
            (s[l], c[l]) = sin_cos(x[l]);
        }
    }
    (s, c)
}

/// [`sin_cos_lanes`] of eight values, compiled for the widest instruction set the CPU has
/// (the same bits on each: the kernel has no multiply-add for the compiler to fuse, and Rust
/// never contracts a multiply and an add into one).
pub fn sin_cos8(x: &[f64; 8]) -> ([f64; 8], [f64; 8]) {
    #[cfg(target_arch = "x86_64")]
    match super::lanes::simd_level() {
        // SAFETY: the CPU supports these features (checked at run time).
        super::lanes::Simd::Avx512 => return unsafe { sin_cos8_avx512(x) },
        super::lanes::Simd::Avx2 => return unsafe { sin_cos8_avx2(x) },
        super::lanes::Simd::None => {}
    }
    sin_cos_lanes(x)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn sin_cos8_avx512(x: &[f64; 8]) -> ([f64; 8], [f64; 8]) {
    sin_cos_lanes(x)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn sin_cos8_avx2(x: &[f64; 8]) -> ([f64; 8], [f64; 8]) {
    sin_cos_lanes(x)
}

#[cfg(test)]
mod tests {
    #[test]
    fn eight_lanes_are_the_scalar_function_bit_for_bit() {
        let mut k = 0u64;
        for i in -20_000i64..20_000 {
            let mut x = [0.0; 8];
            for (l, v) in x.iter_mut().enumerate() {
                k = k
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                *v = i as f64 * 7.3e-3 * (l as f64 + 1.0) + (k >> 11) as f64 * 1e-16;
            }
            if i % 997 == 0 {
                x[3] = [f64::NAN, 2e5, -1e7, f64::INFINITY][(i.unsigned_abs() as usize / 997) % 4];
            }
            let (s, c) = super::sin_cos8(&x);
            for l in 0..8 {
                let (s0, c0) = super::sin_cos(x[l]);
                assert_eq!(s[l].to_bits(), s0.to_bits(), "sin {}", x[l]);
                assert_eq!(c[l].to_bits(), c0.to_bits(), "cos {}", x[l]);
            }
        }
    }

    #[test]
    fn matches_std() {
        let mut worst: f64 = 0.0;
        for i in -200_000..200_000 {
            let x = i as f64 * 1.37e-3 + (i as f64 * 0.618).sin() * 1e-4;
            let (s, c) = super::sin_cos(x);
            let (s0, c0) = x.sin_cos();
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
        }
        for x in [0.0, 1e-300, -1e-8, 1e4, -99_999.9, 1e6, f64::INFINITY] {
            let (s, c) = super::sin_cos(x);
            let (s0, c0) = x.sin_cos();
            assert!(s.to_bits() == s0.to_bits() || (s - s0).abs() < 1e-11, "{x}");
            assert!(c.to_bits() == c0.to_bits() || (c - c0).abs() < 1e-11, "{x}");
        }
        assert!(worst < 4e-16, "worst {worst:e}");
    }
}
