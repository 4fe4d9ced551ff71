//! Lane types of the SIMD kernels: [`V`] holds one f64 per sample of a group of [`W`]
//! samples (one AVX-512 register), [`C`] a complex amplitude of every lane (real and
//! imaginary parts apart). Every operation is an element-wise loop over lanes that the
//! compiler turns into one vector instruction in the AVX-512 / AVX2+FMA builds.
//!
//! The const parameter `F` of the arithmetic says whether the build has FMA: `a·b + c` is
//! fused then and plain otherwise, so the portable build never calls the slow software fma.

#![allow(clippy::needless_range_loop)] // explicit lane loops are what vectorises

/// Samples per SIMD group.
pub const W: usize = 8;

/// One value per lane, 64-byte aligned (a whole cache line, one AVX-512 register).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct V(pub [f64; W]);

/// One complex amplitude per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct C {
    pub re: V,
    pub im: V,
}

/// A 2×2 complex matrix per lane, row-major.
pub type M = [C; 4];

impl V {
    pub const ZERO: V = V([0.0; W]);
    pub const ONE: V = V([1.0; W]);

    #[inline(always)]
    pub fn splat(v: f64) -> V {
        V([v; W])
    }
    #[inline(always)]
    pub fn plus(self, o: V) -> V {
        let mut r = self;
        for l in 0..W {
            r.0[l] += o.0[l];
        }
        r
    }
    #[inline(always)]
    pub fn minus(self, o: V) -> V {
        let mut r = self;
        for l in 0..W {
            r.0[l] -= o.0[l];
        }
        r
    }
    #[inline(always)]
    pub fn times(self, o: V) -> V {
        let mut r = self;
        for l in 0..W {
            r.0[l] *= o.0[l];
        }
        r
    }
    #[inline(always)]
    pub fn negate(self) -> V {
        let mut r = self;
        for l in 0..W {
            r.0[l] = -r.0[l];
        }
        r
    }
    /// `self·b + c`.
    #[inline(always)]
    pub fn fma<const F: bool>(self, b: V, c: V) -> V {
        let mut r = c;
        for l in 0..W {
            r.0[l] = if F {
                self.0[l].mul_add(b.0[l], c.0[l])
            } else {
                self.0[l] * b.0[l] + c.0[l]
            };
        }
        r
    }
    /// `c − self·b`.
    #[inline(always)]
    pub fn fnma<const F: bool>(self, b: V, c: V) -> V {
        self.negate().fma::<F>(b, c)
    }
    /// Sum over lanes.
    #[inline(always)]
    pub fn sum(self) -> f64 {
        self.0.iter().sum()
    }
}

impl C {
    pub const ZERO: C = C {
        re: V::ZERO,
        im: V::ZERO,
    };

    /// The same constant in every lane.
    #[inline(always)]
    pub fn splat(re: f64, im: f64) -> C {
        C {
            re: V::splat(re),
            im: V::splat(im),
        }
    }
    #[inline(always)]
    pub fn scale(self, s: V) -> C {
        C {
            re: self.re.times(s),
            im: self.im.times(s),
        }
    }
    /// `self · b`.
    #[inline(always)]
    pub fn cmul<const F: bool>(self, b: C) -> C {
        C {
            re: self.re.fma::<F>(b.re, self.im.times(b.im).negate()),
            im: self.re.fma::<F>(b.im, self.im.times(b.re)),
        }
    }
    /// `self · b + c`.
    #[inline(always)]
    pub fn mul_add<const F: bool>(self, b: C, c: C) -> C {
        C {
            re: self.re.fma::<F>(b.re, self.im.fnma::<F>(b.im, c.re)),
            im: self.re.fma::<F>(b.im, self.im.fma::<F>(b.re, c.im)),
        }
    }
    /// `conj(self) · b`.
    #[inline(always)]
    pub fn conj_mul<const F: bool>(self, b: C) -> C {
        C {
            re: self.re.fma::<F>(b.re, self.im.times(b.im)),
            im: self.re.fma::<F>(b.im, self.im.times(b.re).negate()),
        }
    }
    /// `Im(conj(self) · b)`.
    #[inline(always)]
    pub fn conj_mul_im<const F: bool>(self, b: C) -> V {
        self.re.fma::<F>(b.im, self.im.times(b.re).negate())
    }
    /// `|self|²`.
    #[inline(always)]
    pub fn norm_sqr<const F: bool>(self) -> V {
        self.re.fma::<F>(self.re, self.im.times(self.im))
    }
}

/// `(m00 a + m01 b, m10 a + m11 b)`.
#[inline(always)]
pub fn mat_vec<const F: bool>(m: &M, a: C, b: C) -> (C, C) {
    (
        m[0].mul_add::<F>(a, m[1].cmul::<F>(b)),
        m[2].mul_add::<F>(a, m[3].cmul::<F>(b)),
    )
}

/// Conjugate transpose of a lane matrix.
#[inline(always)]
pub fn dagger(m: &M) -> M {
    let cj = |c: C| C {
        re: c.re,
        im: c.im.negate(),
    };
    [cj(m[0]), cj(m[2]), cj(m[1]), cj(m[3])]
}

/// The instruction set the lane kernels were built for, picked at run time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Simd {
    Avx512,
    Avx2,
    None,
}

/// The best available build of the kernels on this CPU.
pub fn simd_level() -> Simd {
    #[cfg(target_arch = "x86_64")]
    {
        let (avx2, fma) = (
            std::is_x86_feature_detected!("avx2"),
            std::is_x86_feature_detected!("fma"),
        );
        if avx2 && fma && std::is_x86_feature_detected!("avx512f") {
            return Simd::Avx512;
        }
        if avx2 && fma {
            return Simd::Avx2;
        }
    }
    Simd::None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn complex_lane_arithmetic() {
        let a = C::splat(0.3, -1.2);
        let b = C::splat(-0.7, 0.4);
        let (x, y) = (
            num_complex::Complex64::new(0.3, -1.2),
            num_complex::Complex64::new(-0.7, 0.4),
        );
        let close = |c: C, z: num_complex::Complex64| {
            (c.re.0[3] - z.re).abs() < 1e-15 && (c.im.0[5] - z.im).abs() < 1e-15
        };
        assert!(close(a.cmul::<true>(b), x * y));
        assert!(close(a.cmul::<false>(b), x * y));
        assert!(close(a.mul_add::<true>(b, a), x * y + x));
        assert!(close(a.conj_mul::<true>(b), x.conj() * y));
        assert!((a.conj_mul_im::<false>(b).0[0] - (x.conj() * y).im).abs() < 1e-15);
        assert!((a.norm_sqr::<true>().0[7] - x.norm_sqr()).abs() < 1e-15);
    }
}
