//! The compiled form the batch kernels run: fused single-qubit blocks, merged diagonal
//! layers and CNOTs, scheduled into *stages*.
//!
//! 1. Every run of single-qubit gates on one qubit (between two-qubit gates touching it) is
//!    fused into one 2×2 block ([`Single`]); within it the trailing gates whose angles are
//!    the same for the whole batch form a *suffix* (`ops[split..]`) computed once per batch.
//! 2. Blocks are moved as early as commutation allows: a single-qubit block past any stage
//!    that does not touch its qubit, a diagonal (CZ, RZZ) past other diagonals. The result
//!    alternates [`Stage::Singles`] (blocks on distinct qubits, which commute) with one
//!    merged [`Stage::Diag`], a [`Stage::Cnot`] or a constant two-qubit unitary
//!    ([`Stage::Dense`]): the ansatz's CZ ring is one diagonal, not n of them.
//! 3. When every observable is diagonal, a trailing diagonal stage commutes with them and
//!    is dropped: it changes no expectation, and the derivative of each of its RZZ angles
//!    is Im⟨ψ|O_c Z_aZ_b|ψ⟩ = 0.

use crate::quantum::gates::{Angle, Axis, Gate, M4};
use crate::quantum::unitary::dagger4;

/// A single-qubit operation inside a fused block.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Op1 {
    Rot(Axis, Angle),
    H,
    X,
}

/// Fused single-qubit ops on `q`, applied in order; `ops[split..]` are batch-constant.
/// `slot` indexes the block's per-sample matrix, `prefix_slot` its prefix cos/sin pairs.
#[derive(Clone, Debug)]
pub(crate) struct Single {
    pub q: usize,
    pub ops: Vec<Op1>,
    pub split: usize,
    pub slot: usize,
    pub prefix_slot: usize,
}

/// A product of commuting diagonal gates.
#[derive(Clone, Debug, Default)]
pub(crate) struct Diag {
    pub cz: Vec<(usize, usize)>,
    pub zz: Vec<(usize, usize, Angle)>,
    /// True when no angle depends on the sample.
    pub constant: bool,
}

impl Diag {
    fn touches(&self, q: usize) -> bool {
        self.cz.iter().any(|&(a, b)| a == q || b == q)
            || self.zz.iter().any(|&(a, b, _)| a == q || b == q)
    }
}

#[derive(Clone, Debug)]
pub(crate) enum Stage {
    /// Blocks on distinct qubits (they commute), in slot order.
    Singles(Vec<Single>),
    Diag(Diag),
    /// CNOT (control, target).
    Cnot(usize, usize),
    /// A constant two-qubit unitary `m` on `(a, b)` ([`Gate::Unitary2`]) and `md = m†`.
    Dense(Box<Dense>),
}

/// The matrices of a [`Stage::Dense`].
#[derive(Clone, Debug)]
pub(crate) struct Dense {
    pub a: usize,
    pub b: usize,
    pub m: M4,
    pub md: M4,
}

impl Stage {
    fn touches(&self, q: usize) -> bool {
        match self {
            Stage::Singles(bs) => bs.iter().any(|b| b.q == q),
            Stage::Diag(d) => d.touches(q),
            Stage::Cnot(c, t) => *c == q || *t == q,
            Stage::Dense(d) => d.a == q || d.b == q,
        }
    }
}

/// The scheduled circuit.
#[derive(Clone, Debug, Default)]
pub(crate) struct Schedule {
    pub stages: Vec<Stage>,
    pub n_single: usize,
    pub n_prefix: usize,
    /// How many leading stages are the same for every sample (no encoded angle): their
    /// output state is computed once per batch.
    pub const_prefix: usize,
}

impl Schedule {
    /// True when the circuit is one layer of single-qubit blocks on |0…0⟩: its state is
    /// a product state.
    pub fn is_product(&self) -> bool {
        matches!(self.stages.as_slice(), [] | [Stage::Singles(_)])
    }

    /// Every single-qubit block, in execution order.
    pub fn singles(&self) -> impl Iterator<Item = &Single> {
        self.stages.iter().flat_map(|s| match s {
            Stage::Singles(bs) => bs.as_slice(),
            _ => &[],
        })
    }
}

/// A block before scheduling.
enum Raw {
    Single(usize, Vec<Op1>),
    Diag(Diag),
    Cnot(usize, usize),
    Dense(Box<Dense>),
}

/// Fuse single-qubit runs, in gate order (`gates` are primitives, [`crate::quantum::lower`]).
fn fuse(n: usize, gates: &[Gate]) -> Vec<Raw> {
    let mut raw = Vec::new();
    let mut pending: Vec<Vec<Op1>> = vec![Vec::new(); n];
    let flush = |q: usize, pending: &mut Vec<Vec<Op1>>, raw: &mut Vec<Raw>| {
        let ops = std::mem::take(&mut pending[q]);
        if !ops.is_empty() {
            raw.push(Raw::Single(q, ops));
        }
    };
    for g in gates {
        match *g {
            Gate::Rot { axis, q, angle } => pending[q].push(Op1::Rot(axis, angle)),
            Gate::H(q) => pending[q].push(Op1::H),
            Gate::X(q) => pending[q].push(Op1::X),
            Gate::Cnot(c, t) => {
                flush(c, &mut pending, &mut raw);
                flush(t, &mut pending, &mut raw);
                raw.push(Raw::Cnot(c, t));
            }
            Gate::Cz(a, b) | Gate::Rzz(a, b, _) => {
                flush(a, &mut pending, &mut raw);
                flush(b, &mut pending, &mut raw);
                let mut d = Diag {
                    constant: true,
                    ..Diag::default()
                };
                match *g {
                    Gate::Rzz(_, _, angle) => {
                        d.constant = angle.is_batch_constant();
                        d.zz.push((a, b, angle));
                    }
                    _ => d.cz.push((a, b)),
                }
                raw.push(Raw::Diag(d));
            }
            Gate::Unitary2 { a, b, m } => {
                flush(a, &mut pending, &mut raw);
                flush(b, &mut pending, &mut raw);
                let md = dagger4(&m);
                raw.push(Raw::Dense(Box::new(Dense { a, b, m, md })));
            }
            _ => unreachable!("{} is lowered onto primitives before compiling", g.name()),
        }
    }
    for q in 0..n {
        flush(q, &mut pending, &mut raw);
    }
    raw
}

/// Place each block in the earliest stage that commutation allows (module docs).
fn schedule(raw: Vec<Raw>) -> Vec<Stage> {
    let mut stages: Vec<Stage> = Vec::new();
    for r in raw {
        match r {
            Raw::Single(q, ops) => {
                let after = stages
                    .iter()
                    .rposition(|s| s.touches(q))
                    .map_or(0, |j| j + 1);
                let block = Single {
                    q,
                    ops,
                    split: 0,
                    slot: 0,
                    prefix_slot: 0,
                };
                match stages[after..]
                    .iter_mut()
                    .find(|s| matches!(s, Stage::Singles(_)))
                {
                    Some(Stage::Singles(bs)) => bs.push(block),
                    _ => stages.push(Stage::Singles(vec![block])),
                }
            }
            Raw::Diag(d) => {
                let qs: Vec<usize> =
                    d.cz.iter()
                        .map(|p| [p.0, p.1])
                        .chain(d.zz.iter().map(|p| [p.0, p.1]))
                        .flatten()
                        .collect();
                let after = stages
                    .iter()
                    .rposition(|s| !matches!(s, Stage::Diag(_)) && qs.iter().any(|&q| s.touches(q)))
                    .map_or(0, |j| j + 1);
                match stages[after..]
                    .iter_mut()
                    .find(|s| matches!(s, Stage::Diag(_)))
                {
                    Some(Stage::Diag(m)) => {
                        m.cz.extend(d.cz);
                        m.zz.extend(d.zz);
                        m.constant &= d.constant;
                    }
                    _ => stages.push(Stage::Diag(d)),
                }
            }
            Raw::Cnot(c, t) => stages.push(Stage::Cnot(c, t)),
            Raw::Dense(d) => stages.push(Stage::Dense(d)),
        }
    }
    stages
}

/// Compile a gate list; `diagonal_obs` allows dropping a trailing diagonal stage.
pub(crate) fn compile(n: usize, gates: &[Gate], diagonal_obs: bool) -> Schedule {
    let mut stages = schedule(fuse(n, gates));
    if diagonal_obs && matches!(stages.last(), Some(Stage::Diag(_))) {
        stages.pop();
    }
    let (mut n_single, mut n_prefix) = (0, 0);
    for s in &mut stages {
        if let Stage::Singles(bs) = s {
            for b in bs {
                b.split = b
                    .ops
                    .iter()
                    .rposition(|o| matches!(o, Op1::Rot(_, a) if !a.is_batch_constant()))
                    .map_or(0, |i| i + 1);
                b.slot = n_single;
                b.prefix_slot = n_prefix;
                n_single += 1;
                n_prefix += b.split;
            }
        }
    }
    let const_prefix = stages
        .iter()
        .take_while(|st| match st {
            Stage::Singles(bs) => bs.iter().all(|b| b.split == 0),
            Stage::Diag(d) => d.constant,
            Stage::Cnot(..) | Stage::Dense(_) => true,
        })
        .count();
    Schedule {
        stages,
        n_single,
        n_prefix,
        const_prefix,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantum::AnsatzConfig;

    fn shape(s: &Schedule) -> Vec<String> {
        s.stages
            .iter()
            .map(|st| match st {
                Stage::Singles(bs) => format!("S{}", bs.len()),
                Stage::Diag(d) => format!("D{}", d.cz.len() + d.zz.len()),
                Stage::Cnot(..) => "C".into(),
                Stage::Dense(_) => "U".into(),
            })
            .collect()
    }

    #[test]
    fn the_cz_ring_is_one_diagonal_and_the_last_one_is_dropped() {
        let c = AnsatzConfig::new(4, 3, "Z0 Z1 Z2 Z3").build().unwrap();
        assert_eq!(shape(c.schedule()), ["S4", "D4", "S4", "D4", "S4"]);
        let c = AnsatzConfig::new(4, 2, "X0").build().unwrap();
        assert_eq!(shape(c.schedule()), ["S4", "D4", "S4", "D4"]);
        let mut cfg = AnsatzConfig::new(8, 1, "Z0");
        cfg.convention = crate::quantum::Convention::EncodeFirst;
        assert!(cfg.build().unwrap().schedule().is_product());
    }

    #[test]
    fn blocks_move_only_past_stages_that_commute_with_them() {
        use crate::quantum::{Angle, Circuit, Observable};
        let rx = |q| Gate::Rot {
            axis: Axis::X,
            q,
            angle: Angle::Param(0),
        };
        // RX0, CNOT(0,1), RX2, RX0, CZ(1,2), RX1: RX2 joins the first stage, the second RX0
        // cannot (the CNOT touches qubit 0) and waits for RX1 after the CZ.
        let gates = vec![rx(0), Gate::Cnot(0, 1), rx(2), rx(0), Gate::Cz(1, 2), rx(1)];
        let obs = vec![Observable::parse("X1", 3).unwrap()];
        let c = Circuit::from_gates(3, 0, 1, gates, obs, Vec::new()).unwrap();
        assert_eq!(shape(c.schedule()), ["S2", "C", "D1", "S2"]);
    }
}
