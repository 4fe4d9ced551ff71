//! Reuse of the batched kernels' buffers across calls: each thread's scratch buffers, and
//! the per-chunk partial sums of a VJP ([`Partials`]).
//!
//! Every rayon job of [`crate::quantum::batch`] needs a [`Scratch`] and, for the lane kernel, a
//! [`Lanes`] (at 8 qubits and L = 10 about 0.7 MB: ψ, λ and one checkpoint per stage, W lanes
//! each). Allocating them per job made every call fault in and zero fresh pages and give them
//! back to the system at the end; in a process with two threads that is page-table work
//! under one lock plus TLB shootdowns that interrupt the other core (a profile of
//! `qgail bench circuit --qubits 8 --layers 10 --threads 2` showed page faults, page clearing
//! and unmapping beside the kernels). Here a job takes the buffers its thread kept from the
//! previous call when the circuit has the same shape, and gives them back when it ends.
//!
//! Reuse is safe for the same reason reuse across the chunks of one job is: the kernels
//! write every per-sample buffer before reading it and [`Scratch::reset`] zeroes the
//! accumulators at the start of every chunk. Only circuits up to
//! [`super::LANES_MAX_QUBITS`] qubits are kept (above, a call is long enough that
//! allocating is noise, and a kept state vector would hold tens of MB per thread).

use std::cell::RefCell;
use std::sync::Mutex;

use super::lanes_chunk::Lanes;
use super::prepared::{Prepared, Scratch};
use super::LANES_MAX_QUBITS;

/// What the buffers' sizes depend on: qubits, stages, single-qubit blocks, prefix
/// operations, parameters, and whether lane buffers exist.
type Shape = (usize, usize, usize, usize, usize, bool);

type Kept = (Shape, Scratch, Option<Lanes>);

thread_local! {
    static KEPT: RefCell<Option<Kept>> = const { RefCell::new(None) };
}

fn shape(p: &Prepared, lanes: bool) -> Shape {
    let c = p.circuit;
    let s = c.schedule();
    (
        c.num_qubits(),
        s.stages.len(),
        s.n_single,
        s.n_prefix,
        c.num_params(),
        lanes,
    )
}

/// One job's buffers; dropping it hands them back to its thread.
pub(in crate::quantum) struct Buffers(Option<Kept>);

impl Buffers {
    /// This thread's kept buffers if they fit `p` (with lane buffers iff `lanes`), else new ones.
    pub(in crate::quantum) fn take(p: &Prepared, lanes: bool) -> Self {
        let want = shape(p, lanes);
        let kept = KEPT
            .with(|k| k.borrow_mut().take())
            .filter(|(s, _, _)| *s == want);
        Self(Some(kept.unwrap_or_else(|| {
            (want, Scratch::new(p.circuit), lanes.then(|| Lanes::new(p)))
        })))
    }

    /// The scratch and, for the lane kernel, the lane buffers.
    pub(in crate::quantum) fn parts(&mut self) -> (&mut Scratch, Option<&mut Lanes>) {
        let (_, s, l) = self.0.as_mut().expect("buffers are present until dropped");
        (s, l.as_mut())
    }
}

impl Drop for Buffers {
    fn drop(&mut self) {
        if let Some(kept) = self.0.take().filter(|k| k.0 .0 <= LANES_MAX_QUBITS) {
            // A thread that is exiting has no store left; the buffers are then freed.
            let _ = KEPT.try_with(|k| *k.borrow_mut() = Some(kept));
        }
    }
}

/// Buffers of per-chunk partial sums kept between calls (a few: calls may run at once).
static PARTIALS: Mutex<Vec<Vec<f64>>> = Mutex::new(Vec::new());

/// How many partial buffers are kept, and the largest kept (values; 16 MiB).
const KEEP_PARTIALS: usize = 4;
const KEEP_PARTIALS_LEN: usize = 1 << 21;

/// One call's per-chunk partial sums (`len` values, not cleared: every chunk overwrites
/// its whole slot). Reused because a fresh buffer every call is either zeroed by the
/// calling thread, so that the other cores' writes must take every line from its cache,
/// or, above the allocator's mmap threshold, faulted in page by page; a heap vector per
/// chunk, as before, also moves the allocator's bookkeeping between the cores when the
/// calling thread frees what another allocated.
pub(in crate::quantum) struct Partials(Vec<f64>);

impl Partials {
    pub(in crate::quantum) fn take(len: usize) -> Self {
        let kept = PARTIALS.lock().unwrap_or_else(|e| e.into_inner()).pop();
        let mut v = kept.unwrap_or_default();
        if v.len() < len {
            v.resize(len, 0.0);
        }
        v.truncate(len);
        Self(v)
    }

    pub(in crate::quantum) fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.0
    }

    pub(in crate::quantum) fn as_slice(&self) -> &[f64] {
        &self.0
    }
}

impl Drop for Partials {
    fn drop(&mut self) {
        if self.0.capacity() > KEEP_PARTIALS_LEN {
            return;
        }
        let mut kept = PARTIALS.lock().unwrap_or_else(|e| e.into_inner());
        if kept.len() < KEEP_PARTIALS {
            kept.push(std::mem::take(&mut self.0));
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::quantum::batch::{vjp_with, Kernel};
    use crate::quantum::{adjoint_ref, AnsatzConfig, Circuit};

    fn circuit(observable: &str) -> Circuit {
        AnsatzConfig::new(4, 2, observable).build().unwrap()
    }

    #[test]
    fn partials_have_the_length_asked_for_whatever_was_kept() {
        use super::{Partials, KEEP_PARTIALS_LEN};
        for len in [10, 5, 20, 0, KEEP_PARTIALS_LEN + 1, 3] {
            let mut p = Partials::take(len);
            assert_eq!(p.as_slice().len(), len);
            p.as_mut_slice().fill(len as f64);
        }
    }

    #[test]
    fn kept_buffers_give_the_reference_result_on_a_new_circuit_of_the_same_shape() {
        // One thread, so the second call reuses the first call's buffers: the same circuit
        // shape with other parameters and inputs must still match the plain reference.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        pool.install(|| {
            for (call, obs, kernel) in [
                (0, "Z0", Kernel::Lanes),
                (1, "Z3", Kernel::Lanes),
                (2, "Z1", Kernel::Scalar),
                (3, "Z2", Kernel::Lanes),
            ] {
                let c = circuit(obs);
                let (np, ni, k) = (c.num_params(), c.num_inputs(), c.num_outputs());
                let params: Vec<f64> = (0..np)
                    .map(|i| 0.3 * i as f64 - 0.7 * call as f64)
                    .collect();
                let batch = 37;
                let inputs: Vec<f64> = (0..batch * ni)
                    .map(|i| (i as f64 * 0.11 + call as f64).sin())
                    .collect();
                let cot: Vec<f64> = (0..batch * k).map(|i| (i as f64 * 0.37).cos()).collect();
                let got = vjp_with(kernel, &c, &params, &inputs, batch, &cot).unwrap();
                let want = adjoint_ref::vjp(&c, &params, &inputs, batch, &cot).unwrap();
                for (a, b) in got.out.iter().zip(&want.out) {
                    assert!((a - b).abs() < 1e-12, "call {call}: {a} vs {b}");
                }
                for (a, b) in got.dparams.iter().zip(&want.dparams) {
                    assert!((a - b).abs() < 1e-10, "call {call}: {a} vs {b}");
                }
                for (a, b) in got.dinputs.iter().zip(&want.dinputs) {
                    assert!((a - b).abs() < 1e-10, "call {call}: {a} vs {b}");
                }
            }
        });
    }
}
