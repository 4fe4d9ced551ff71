//! The batch-constant parts of a [`Prepared`] kept between calls on the same thread.
//!
//! A policy calls its circuit once per environment step of a rollout or an evaluation, a
//! batch of one row per environment, and between two updates the parameters do not change:
//! the suffix matrices, τ maps, constant diagonals and constant leading state
//! ([`Prepared::compute`]) are the same for hundreds of calls. Recomputing them (a sine and
//! cosine per constant rotation, a few 2 × 2 products per block) was about 4 % of a
//! CartPole QGAIL run. Here each thread keeps the parts of its last [`KEEP`] calls, keyed
//! by the circuit's identity ([`Circuit::id`], which a clone shares: a circuit never
//! changes after it is built) and the parameters' bits; a hit is the same computation's
//! result, so every output is unchanged bit for bit. Circuits above
//! [`super::LANES_MAX_QUBITS`] qubits are not kept (their constant diagonals and leading
//! state are large, and their calls long enough that preparing is noise).

use std::cell::RefCell;
use std::sync::Arc;

use num_complex::Complex64 as C64;

use super::prepared::{PrepDiag, PrepSingle, Prepared};
use super::LANES_MAX_QUBITS;
use crate::quantum::circuit::Circuit;

/// Entries kept per thread (a run alternates between few circuits: the policy's, and the
/// reported one's in an evaluation).
const KEEP: usize = 4;

struct Entry {
    circuit: u64,
    params: Vec<u64>,
    singles: Arc<Vec<PrepSingle>>,
    diags: Arc<Vec<PrepDiag>>,
    psi_const: Arc<Vec<C64>>,
}

thread_local! {
    /// Most recently used first.
    static KEPT: RefCell<Vec<Entry>> = const { RefCell::new(Vec::new()) };
}

fn same_bits(kept: &[u64], params: &[f64]) -> bool {
    kept.len() == params.len() && kept.iter().zip(params).all(|(k, p)| *k == p.to_bits())
}

/// The kept parts for `circuit` at `params`, if this thread has them.
pub(in crate::quantum) fn get<'a>(circuit: &'a Circuit, params: &'a [f64]) -> Option<Prepared<'a>> {
    KEPT.try_with(|k| {
        let mut kept = k.borrow_mut();
        let i = kept
            .iter()
            .position(|e| e.circuit == circuit.id() && same_bits(&e.params, params))?;
        let e = kept.remove(i);
        let p = Prepared {
            circuit,
            params,
            singles: e.singles.clone(),
            diags: e.diags.clone(),
            psi_const: e.psi_const.clone(),
        };
        kept.insert(0, e);
        Some(p)
    })
    .ok()
    .flatten()
}

/// Keep `p`'s parts (the oldest entry makes room).
pub(in crate::quantum) fn put(p: &Prepared) {
    if p.circuit.num_qubits() > LANES_MAX_QUBITS {
        return;
    }
    let e = Entry {
        circuit: p.circuit.id(),
        params: p.params.iter().map(|x| x.to_bits()).collect(),
        singles: p.singles.clone(),
        diags: p.diags.clone(),
        psi_const: p.psi_const.clone(),
    };
    // A thread that is exiting has no store left; nothing is kept then.
    let _ = KEPT.try_with(|k| {
        let mut kept = k.borrow_mut();
        kept.truncate(KEEP - 1);
        kept.insert(0, e);
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantum::AnsatzConfig;

    fn assert_same(a: &Prepared, b: &Prepared) {
        let bits = |v: &[C64]| -> Vec<(u64, u64)> {
            v.iter().map(|c| (c.re.to_bits(), c.im.to_bits())).collect()
        };
        assert_eq!(a.singles.len(), b.singles.len());
        for (x, y) in a.singles.iter().zip(b.singles.iter()) {
            assert_eq!(bits(&x.suffix), bits(&y.suffix));
            assert_eq!(format!("{:?}", x.cols), format!("{:?}", y.cols));
            assert_eq!(format!("{:?}", x.rows), format!("{:?}", y.rows));
        }
        assert_eq!(a.diags.len(), b.diags.len());
        for (x, y) in a.diags.iter().zip(b.diags.iter()) {
            match (x, y) {
                (PrepDiag::Signs(x), PrepDiag::Signs(y)) => assert_eq!(x, y),
                (PrepDiag::Phases(x), PrepDiag::Phases(y)) => assert_eq!(bits(x), bits(y)),
                (PrepDiag::PerSample, PrepDiag::PerSample) | (PrepDiag::None, PrepDiag::None) => {}
                _ => panic!("different diagonal kinds"),
            }
        }
        assert_eq!(bits(&a.psi_const), bits(&b.psi_const));
    }

    /// Whatever was kept before, `new` gives what `compute` gives: after other parameters,
    /// other circuits of the same shape, and more circuits than are kept.
    #[test]
    fn a_kept_preparation_is_the_computed_one() {
        let circuits: Vec<Circuit> = (0..KEEP + 2)
            .map(|k| {
                let obs = if k % 2 == 0 { "ZZZZ" } else { "XZIZ" };
                AnsatzConfig::new(4, 2 + k % 3, obs).build().unwrap()
            })
            .collect();
        let mut r = crate::rng::rng(5);
        use rand::Rng as _;
        let params: Vec<Vec<Vec<f64>>> = circuits
            .iter()
            .map(|c| {
                (0..3)
                    .map(|_| {
                        (0..c.num_params())
                            .map(|_| r.random_range(-3.0..3.0))
                            .collect()
                    })
                    .collect()
            })
            .collect();
        for round in 0..3 {
            for (c, ps) in circuits.iter().zip(&params) {
                for p in ps.iter().skip(round % 2) {
                    assert_same(&Prepared::new(c, p), &Prepared::compute(c, p));
                    // The same parameters again: a hit.
                    assert_same(&Prepared::new(c, p), &Prepared::compute(c, p));
                }
            }
        }
        // A clone is the same circuit; a rebuilt one is another.
        let c = &circuits[0];
        let d = c.clone();
        assert_eq!(c.id(), d.id());
        let e = AnsatzConfig::new(4, 2, "ZZZZ").build().unwrap();
        assert_ne!(c.id(), e.id());
        assert_same(
            &Prepared::new(&d, &params[0][0]),
            &Prepared::compute(c, &params[0][0]),
        );
        // One parameter changed in its last bit is a miss.
        let mut q = params[0][0].clone();
        q[0] = f64::from_bits(q[0].to_bits() ^ 1);
        assert_same(&Prepared::new(c, &q), &Prepared::compute(c, &q));
    }
}
