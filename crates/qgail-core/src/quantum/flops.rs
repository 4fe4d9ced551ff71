//! Floating-point operations per sample that a kernel executes, for the achieved GFLOP/s
//! that `qgail bench circuit` and the criterion bench print.
//!
//! Counted: the arithmetic on state vectors (everything whose cost grows with 2^n), one
//! flop per real addition, subtraction or multiplication, two per fused multiply-add,
//! sign changes free. A 2×2 complex block on one amplitude pair is 28 (four complex
//! products of 6, two complex additions of 2); τ of a pair 24 (`lanes_ops::tau_pair` and
//! the two Im(conj λ ψ) terms). Not counted: the per-sample work whose cost does not grow
//! with 2^n (block matrices, sines and cosines of the encoding angles, the prefix
//! gradients), which matters only at a few qubits; the product kernel, which has no state
//! vector, is counted by its Bloch-vector products alone. The figures follow what the
//! kernels do (the shortcuts of `adjoint.md` included), so samples/s × flops is the
//! arithmetic rate the hardware achieved, not a nominal one.

use super::batch::Kernel;
use super::circuit::Circuit;
use super::kernels::compile::Stage;
use super::kernels::prepared::{PrepDiag, Prepared};

/// Flops per sample of the forward pass, and of forward + VJP together.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Flops {
    pub forward: u64,
    pub vjp: u64,
}

const PAIR: u64 = 28;
const TAU_PAIR: u64 = 24;

/// Flops per sample of `kernel` (as [`super::batch::forward_with`] would choose it) on `c`.
pub fn per_sample(c: &Circuit, kernel: Kernel) -> Flops {
    let kernel = match kernel {
        Kernel::Product if !c.schedule().is_product() => Kernel::auto(c),
        k => k,
    };
    if kernel == Kernel::Product {
        return product(c);
    }
    let n = c.num_qubits() as u32;
    let (dim, pairs) = (1u64 << n, 1u64 << (n - 1));
    let params = vec![0.0; c.num_params()];
    let p = Prepared::new(c, &params);
    let lanes = kernel == Kernel::Lanes;
    let (mut fwd, mut bwd) = (0u64, 0u64);
    // Lanes: the batch-constant leading stages run once per batch; λ is summed there.
    let k0 = if lanes { c.schedule().const_prefix } else { 0 };
    if k0 > 0 {
        bwd += 2 * dim;
    }
    for (si, st) in c.schedule().stages.iter().enumerate().skip(k0) {
        match st {
            Stage::Singles(bs) if si == 0 && lanes => {
                // Product start; τ read without undoing.
                fwd += 12 * (dim - 1);
                bwd += bs.len() as u64 * pairs * TAU_PAIR;
            }
            Stage::Singles(bs) => {
                fwd += bs.len() as u64 * pairs * PAIR;
                // Lanes: τ from the checkpoint, then undo on λ; scalar: undo on ψ and λ.
                let undo = if lanes { PAIR } else { 2 * PAIR };
                bwd += bs.len() as u64 * pairs * (TAU_PAIR + undo);
            }
            Stage::Diag(d) => {
                let per = match p.diags[si] {
                    PrepDiag::Signs(_) => 2,
                    _ => 6,
                };
                fwd += dim * per;
                let zz =
                    d.zz.iter()
                        .filter(|z| !matches!(z.2, super::Angle::Const(_)))
                        .count();
                let undo = if lanes { per } else { 2 * per };
                bwd += dim * (undo + if zz > 0 { 3 + zz as u64 } else { 0 });
            }
            Stage::Cnot(..) => {}
            Stage::Dense(_) => {
                // Per group of four amplitudes, four rows of four complex products: 16·6
                // + 12 complex additions of 2 = 120, i.e. 30 per amplitude.
                fwd += 30 * dim;
                bwd += if lanes { 30 } else { 60 } * dim;
            }
        }
    }
    let k = c.num_outputs() as u64;
    match &c.obs_diag {
        Some(_) => {
            fwd += dim * (3 + 2 * k);
            bwd += dim * (2 * k + 2);
        }
        None => {
            let terms: u64 = c.observables().iter().map(|o| o.terms.len() as u64).sum();
            fwd += dim * 8 * terms;
            bwd += dim * 8 * terms;
        }
    }
    Flops {
        forward: fwd,
        vjp: fwd + bwd,
    }
}

fn product(c: &Circuit) -> Flops {
    let blocks = c.schedule().singles().count() as u64;
    let mut fwd = 8 * blocks;
    let mut bwd = 0;
    for o in c.observables() {
        for (_, ps) in &o.terms {
            let w = u64::from((ps.x | ps.z).count_ones());
            fwd += w + 1;
            // Per qubit of the string: the product of the others and two τ updates.
            bwd += w * (w + 1 + 6);
        }
    }
    Flops {
        forward: fwd,
        vjp: fwd + bwd,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantum::AnsatzConfig;

    #[test]
    fn counts_follow_the_kernel() {
        // 4 qubits, L = 2, encode-first: product start (12·15), CZ signs (2·16), 4 blocks
        // (4·8·28), one diagonal observable (16·5); the last CZ ring is dropped.
        let mut cfg = AnsatzConfig::new(4, 2, "Z0 Z1 Z2 Z3");
        cfg.convention = crate::quantum::Convention::EncodeFirst;
        let c = cfg.build().unwrap();
        let f = per_sample(&c, Kernel::Lanes);
        assert_eq!(f.forward, 12 * 15 + 2 * 16 + 4 * 8 * 28 + 16 * 5);
        let s = per_sample(&c, Kernel::Scalar);
        assert_eq!(s.forward, 8 * 8 * 28 + 2 * 16 + 16 * 5);
        assert!(s.vjp > f.vjp && f.vjp > f.forward);
        // Paper convention: the first variational layer and its CZ ring are the same for
        // every sample, so the lanes do only the second layer per sample.
        let c = AnsatzConfig::new(4, 2, "Z0 Z1 Z2 Z3").build().unwrap();
        assert_eq!(per_sample(&c, Kernel::Lanes).forward, 4 * 8 * 28 + 16 * 5);
    }
}
