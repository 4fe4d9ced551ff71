//! Chunk drivers of the lane kernels: groups of [`W`] samples (the last one padded by
//! repeating its last sample with a zero cotangent; padded lanes are discarded), and the
//! run-time choice of the AVX-512, AVX2+FMA or portable build.

use super::lanes::{simd_level, Simd, V, W};
use super::lanes_sweep::{backward_lanes, forward_lanes};
pub(in crate::quantum) use super::lanes_sweep::{Lanes, LanesRecord};
use super::prepared::{Prepared, Scratch};

fn row(inputs: &[f64], ni: usize, i: usize) -> &[f64] {
    &inputs[i * ni..(i + 1) * ni]
}

#[inline(always)]
fn forward_chunk_impl<const F: bool>(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    inputs: &[f64],
    first: usize,
    oc: &mut [f64],
    mut records: Option<&mut Vec<LanesRecord>>,
) {
    let (ni, k) = (p.circuit.num_inputs(), p.circuit.num_outputs());
    let m = oc.len() / k;
    let mut h = vec![V::ZERO; k];
    for g in (0..m).step_by(W) {
        let xs: [&[f64]; W] = std::array::from_fn(|l| row(inputs, ni, first + (g + l).min(m - 1)));
        forward_lanes::<F>(p, s, ls, &xs, &mut h, records.is_some());
        if let Some(r) = records.as_mut() {
            r.push(ls.record());
        }
        for l in 0..W.min(m - g) {
            for (kk, hk) in h.iter().enumerate() {
                oc[(g + l) * k + kk] = hk.0[l];
            }
        }
    }
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn vjp_chunk_impl<const F: bool>(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    inputs: &[f64],
    cot: &[f64],
    first: usize,
    oc: &mut [f64],
    dc: &mut [f64],
    mut records: Option<&mut [LanesRecord]>,
) {
    let (ni, k) = (p.circuit.num_inputs(), p.circuit.num_outputs());
    let m = oc.len() / k;
    let mut h = vec![V::ZERO; k];
    let mut cl = vec![V::ZERO; k];
    let mut dxbuf = vec![0.0; W * ni.max(1)];
    for g in (0..m).step_by(W) {
        let active = W.min(m - g);
        let xs: [&[f64]; W] = std::array::from_fn(|l| row(inputs, ni, first + (g + l).min(m - 1)));
        match records.as_mut() {
            Some(r) => ls.restore(&mut r[g / W]),
            None => forward_lanes::<F>(p, s, ls, &xs, &mut h, true),
        }
        for (kk, c) in cl.iter_mut().enumerate() {
            for (l, v) in c.0.iter_mut().enumerate() {
                *v = if l < active {
                    cot[(first + g + l) * k + kk]
                } else {
                    0.0
                };
            }
        }
        dxbuf.fill(0.0);
        {
            let mut dxs: [&mut [f64]; W] = std::array::from_fn(|_| &mut [][..]);
            if ni > 0 {
                for (d, chunk) in dxs.iter_mut().zip(dxbuf.chunks_mut(ni)) {
                    *d = chunk;
                }
            }
            backward_lanes::<F>(p, s, ls, &xs, &cl, &mut dxs);
        }
        for l in 0..active {
            if records.is_none() {
                for (kk, hk) in h.iter().enumerate() {
                    oc[(g + l) * k + kk] = hk.0[l];
                }
            }
            if ni > 0 {
                dc[(g + l) * ni..(g + l + 1) * ni].copy_from_slice(&dxbuf[l * ni..(l + 1) * ni]);
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn forward_chunk_avx2(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    inputs: &[f64],
    first: usize,
    oc: &mut [f64],
    records: Option<&mut Vec<LanesRecord>>,
) {
    forward_chunk_impl::<true>(p, s, ls, inputs, first, oc, records)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn forward_chunk_avx512(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    inputs: &[f64],
    first: usize,
    oc: &mut [f64],
    records: Option<&mut Vec<LanesRecord>>,
) {
    forward_chunk_impl::<true>(p, s, ls, inputs, first, oc, records)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn vjp_chunk_avx2(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    inputs: &[f64],
    cot: &[f64],
    first: usize,
    oc: &mut [f64],
    dc: &mut [f64],
    records: Option<&mut [LanesRecord]>,
) {
    vjp_chunk_impl::<true>(p, s, ls, inputs, cot, first, oc, dc, records)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn vjp_chunk_avx512(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    inputs: &[f64],
    cot: &[f64],
    first: usize,
    oc: &mut [f64],
    dc: &mut [f64],
    records: Option<&mut [LanesRecord]>,
) {
    vjp_chunk_impl::<true>(p, s, ls, inputs, cot, first, oc, dc, records)
}

/// Forward of the samples `first..first + oc.len()/K` into `oc`; with `records`, each
/// group's record for the adjoint sweep is pushed onto it.
pub(in crate::quantum) fn forward_chunk(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    inputs: &[f64],
    first: usize,
    oc: &mut [f64],
    records: Option<&mut Vec<LanesRecord>>,
) {
    #[cfg(target_arch = "x86_64")]
    match simd_level() {
        // SAFETY: the CPU supports these features (checked at run time).
        Simd::Avx512 => {
            return unsafe { forward_chunk_avx512(p, s, ls, inputs, first, oc, records) }
        }
        Simd::Avx2 => return unsafe { forward_chunk_avx2(p, s, ls, inputs, first, oc, records) },
        Simd::None => {}
    }
    forward_chunk_impl::<false>(p, s, ls, inputs, first, oc, records)
}

/// Forward and adjoint sweep of a chunk; parameter gradients accumulate in `s`. With
/// `records` (one per group, from [`forward_chunk`] on the same samples and parameters)
/// the forward sweep is not run again and `oc` is left as it is.
#[allow(clippy::too_many_arguments)]
pub(in crate::quantum) fn vjp_chunk(
    p: &Prepared,
    s: &mut Scratch,
    ls: &mut Lanes,
    inputs: &[f64],
    cot: &[f64],
    first: usize,
    oc: &mut [f64],
    dc: &mut [f64],
    records: Option<&mut [LanesRecord]>,
) {
    #[cfg(target_arch = "x86_64")]
    match simd_level() {
        // SAFETY: the CPU supports these features (checked at run time).
        Simd::Avx512 => {
            return unsafe { vjp_chunk_avx512(p, s, ls, inputs, cot, first, oc, dc, records) }
        }
        Simd::Avx2 => {
            return unsafe { vjp_chunk_avx2(p, s, ls, inputs, cot, first, oc, dc, records) }
        }
        Simd::None => {}
    }
    vjp_chunk_impl::<false>(p, s, ls, inputs, cot, first, oc, dc, records)
}
