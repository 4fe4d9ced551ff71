//! A validated circuit: gates over a flat parameter vector, the observables, the named
//! parameter groups, and the compiled block form the fast simulator runs.
//!
//! Compilation fuses every run of single-qubit gates on one qubit (between two-qubit
//! gates touching it) into one 2×2 block, and every run of consecutive diagonal two-qubit
//! gates (CZ, RZZ) into one diagonal. Within a fused block the trailing gates whose angles
//! are the same for the whole batch form a *suffix* whose matrix is computed once per
//! batch; only the leading encoding gates are evaluated per sample.

use std::ops::Range;

use super::gates::{Angle, Axis, Gate, Scale};
use super::observable::Observable;
use super::{QuantumError, MAX_QUBITS};

/// A named contiguous range of the flat parameter vector.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GroupRange {
    pub name: String,
    pub range: Range<usize>,
}

/// A single-qubit operation inside a fused block.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Op1 {
    Rot(Axis, Angle),
    H,
    X,
}

#[derive(Clone, Debug)]
pub(crate) enum Block {
    /// Fused single-qubit ops on `q`, applied in order; `ops[split..]` are batch-constant.
    /// `slot` indexes this block's per-sample matrix, `prefix_slot` its prefix cos/sin.
    Single {
        q: usize,
        ops: Vec<Op1>,
        split: usize,
        slot: usize,
        prefix_slot: usize,
    },
    /// Product of commuting diagonal gates.
    Diag {
        cz: Vec<(usize, usize)>,
        zz: Vec<(usize, usize, Angle)>,
        constant: bool,
    },
    /// CNOT (control, target).
    Cnot(usize, usize),
}

/// A circuit ready to simulate. Build it with [`Circuit::from_gates`] or, for the paper's
/// ansatz, [`crate::quantum::AnsatzConfig::build`].
#[derive(Clone, Debug)]
pub struct Circuit {
    n: usize,
    n_inputs: usize,
    n_params: usize,
    gates: Vec<Gate>,
    observables: Vec<Observable>,
    groups: Vec<GroupRange>,
    pub(crate) blocks: Vec<Block>,
    pub(crate) n_single: usize,
    pub(crate) n_prefix: usize,
    /// `Some(d)` when every observable is diagonal: `d[k][x] = ⟨x|O_k|x⟩`.
    pub(crate) obs_diag: Option<Vec<Vec<f64>>>,
}

/// Bytes of one n-qubit state vector of `Complex<f64>`.
pub fn state_bytes(n: usize) -> u128 {
    16u128 << n
}

pub(crate) fn human_bytes(b: u128) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = b as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < units.len() {
        v /= 1024.0;
        u += 1;
    }
    format!("{v:.0} {}", units[u])
}

/// Check a qubit count against `1 ≤ n ≤ MAX_QUBITS`.
pub fn check_qubits(n: usize) -> Result<(), QuantumError> {
    if n == 0 || n > MAX_QUBITS {
        let need = if n > 200 {
            "an astronomical amount".to_string()
        } else {
            human_bytes(state_bytes(n))
        };
        return Err(QuantumError::Qubits { n, need });
    }
    Ok(())
}

impl Circuit {
    /// Validate and compile. `groups` name ranges of the `n_params` parameters (they must
    /// tile `0..n_params` in order); pass an empty list for a single group called `var`.
    pub fn from_gates(
        n: usize,
        n_inputs: usize,
        n_params: usize,
        gates: Vec<Gate>,
        observables: Vec<Observable>,
        groups: Vec<GroupRange>,
    ) -> Result<Self, QuantumError> {
        check_qubits(n)?;
        if observables.is_empty() {
            return Err(QuantumError::Invalid(
                "the circuit needs at least one observable".into(),
            ));
        }
        for (k, o) in observables.iter().enumerate() {
            for (c, p) in &o.terms {
                if !c.is_finite() || (p.x | p.z) >> n != 0 {
                    return Err(QuantumError::Invalid(format!(
                        "observable {k} does not fit {n} qubits"
                    )));
                }
            }
        }
        for (i, g) in gates.iter().enumerate() {
            let qs = g.qubits();
            if let Some(&q) = qs.iter().find(|&&q| q >= n) {
                return Err(QuantumError::Invalid(format!(
                    "gate {i} ({}) acts on qubit {q} but n = {n}",
                    g.name()
                )));
            }
            if qs.len() == 2 && qs[0] == qs[1] {
                return Err(QuantumError::Invalid(format!(
                    "gate {i} ({}) acts twice on qubit {}",
                    g.name(),
                    qs[0]
                )));
            }
            if let Some(a) = g.angle() {
                check_angle(&a, i, n_inputs, n_params)?;
            }
        }
        let groups = if groups.is_empty() {
            vec![GroupRange {
                name: "var".into(),
                range: 0..n_params,
            }]
        } else {
            groups
        };
        let mut end = 0;
        for g in &groups {
            if g.range.start != end {
                return Err(QuantumError::Invalid(
                    "parameter groups must tile the parameter vector".into(),
                ));
            }
            end = g.range.end;
        }
        if end != n_params {
            return Err(QuantumError::Invalid(
                "parameter groups must tile the parameter vector".into(),
            ));
        }
        let (blocks, n_single, n_prefix) = compile(n, &gates);
        let dim = 1usize << n;
        let obs_diag = observables
            .iter()
            .all(Observable::is_diagonal)
            .then(|| observables.iter().map(|o| o.diagonal(dim)).collect());
        Ok(Self {
            n,
            n_inputs,
            n_params,
            gates,
            observables,
            groups,
            blocks,
            n_single,
            n_prefix,
            obs_diag,
        })
    }

    /// Number of qubits.
    pub fn num_qubits(&self) -> usize {
        self.n
    }
    /// Length of one sample's input vector `s`.
    pub fn num_inputs(&self) -> usize {
        self.n_inputs
    }
    /// Total number of trainable circuit parameters (all groups).
    pub fn num_params(&self) -> usize {
        self.n_params
    }
    /// Number of observables K (length of **h**).
    pub fn num_outputs(&self) -> usize {
        self.observables.len()
    }
    /// The gate list, in application order.
    pub fn gates(&self) -> &[Gate] {
        &self.gates
    }
    /// The observables.
    pub fn observables(&self) -> &[Observable] {
        &self.observables
    }
    /// Parameter groups (`var`, `ent`, `enc` for the ansatz; only non-empty ones).
    pub fn groups(&self) -> &[GroupRange] {
        &self.groups
    }
    /// Number of parameters in the group `name` (0 if absent).
    pub fn num_params_in(&self, name: &str) -> usize {
        self.group(name).map_or(0, |r| r.len())
    }
    /// The range of group `name` in the flat parameter vector.
    pub fn group(&self, name: &str) -> Option<Range<usize>> {
        self.groups
            .iter()
            .find(|g| g.name == name)
            .map(|g| g.range.clone())
    }

    /// Check one call's shapes and values: `inputs` is `[B, n_inputs]` row-major.
    pub fn check_call(&self, inputs: &[f64], params: &[f64]) -> Result<usize, QuantumError> {
        if params.len() != self.n_params {
            return Err(QuantumError::ParamCount {
                expected: self.n_params,
                got: params.len(),
            });
        }
        if let Some(i) = params.iter().position(|v| !v.is_finite()) {
            return Err(QuantumError::NonFinite {
                what: format!("parameter {i}"),
            });
        }
        let ni = self.n_inputs.max(1);
        if self.n_inputs == 0 && !inputs.is_empty()
            || self.n_inputs > 0 && !inputs.len().is_multiple_of(ni)
        {
            return Err(QuantumError::InputShape {
                n_inputs: self.n_inputs,
                len: inputs.len(),
            });
        }
        if let Some(i) = inputs.iter().position(|v| !v.is_finite()) {
            return Err(QuantumError::NonFinite {
                what: format!("input {} of sample {}", i % ni, i / ni),
            });
        }
        Ok(if self.n_inputs == 0 {
            1
        } else {
            inputs.len() / ni
        })
    }
}

fn check_angle(a: &Angle, i: usize, n_inputs: usize, n_params: usize) -> Result<(), QuantumError> {
    let bad_p = |p: usize| {
        QuantumError::Invalid(format!(
            "gate {i} uses parameter {p} but there are {n_params}"
        ))
    };
    match *a {
        Angle::Const(v) if !v.is_finite() => Err(QuantumError::NonFinite {
            what: format!("angle of gate {i}"),
        }),
        Angle::Param(p) if p >= n_params => Err(bad_p(p)),
        Angle::Input { input, scale } => {
            if input >= n_inputs {
                return Err(QuantumError::Invalid(format!(
                    "gate {i} reads input {input} but there are {n_inputs}"
                )));
            }
            match scale {
                Scale::Param(p) if p >= n_params => Err(bad_p(p)),
                Scale::Fixed(v) if !v.is_finite() => Err(QuantumError::NonFinite {
                    what: format!("scale of gate {i}"),
                }),
                _ => Ok(()),
            }
        }
        _ => Ok(()),
    }
}

fn compile(n: usize, gates: &[Gate]) -> (Vec<Block>, usize, usize) {
    let mut blocks: Vec<Block> = Vec::new();
    let mut pending: Vec<Vec<Op1>> = vec![Vec::new(); n];
    let (mut n_single, mut n_prefix) = (0, 0);
    let mut flush = |q: usize, pending: &mut Vec<Vec<Op1>>, blocks: &mut Vec<Block>| -> bool {
        let ops = std::mem::take(&mut pending[q]);
        if ops.is_empty() {
            return false;
        }
        let split = ops
            .iter()
            .rposition(|o| matches!(o, Op1::Rot(_, a) if !a.is_batch_constant()))
            .map_or(0, |i| i + 1);
        blocks.push(Block::Single {
            q,
            ops,
            split,
            slot: n_single,
            prefix_slot: n_prefix,
        });
        n_single += 1;
        n_prefix += split;
        true
    };
    for g in gates {
        match *g {
            Gate::Rot { axis, q, angle } => pending[q].push(Op1::Rot(axis, angle)),
            Gate::H(q) => pending[q].push(Op1::H),
            Gate::X(q) => pending[q].push(Op1::X),
            Gate::Cnot(c, t) => {
                flush(c, &mut pending, &mut blocks);
                flush(t, &mut pending, &mut blocks);
                blocks.push(Block::Cnot(c, t));
            }
            Gate::Cz(a, b) | Gate::Rzz(a, b, _) => {
                flush(a, &mut pending, &mut blocks);
                flush(b, &mut pending, &mut blocks);
                if !matches!(blocks.last(), Some(Block::Diag { .. })) {
                    blocks.push(Block::Diag {
                        cz: Vec::new(),
                        zz: Vec::new(),
                        constant: true,
                    });
                }
                if let Some(Block::Diag { cz, zz, constant }) = blocks.last_mut() {
                    match *g {
                        Gate::Cz(..) => cz.push((a, b)),
                        Gate::Rzz(_, _, angle) => {
                            *constant &= angle.is_batch_constant();
                            zz.push((a, b, angle))
                        }
                        _ => unreachable!(),
                    }
                }
            }
        }
    }
    for q in 0..n {
        flush(q, &mut pending, &mut blocks);
    }
    (blocks, n_single, n_prefix)
}

impl Circuit {
    /// Seeded initial parameters: `enc` scales λ = 1 (as in the peer scripts), every other
    /// parameter uniform in [0, 2π) (ν ∈ [0, 2π], section 3.1). Drawn from `crate::rng`.
    pub fn init_params(&self, seed: u64) -> Vec<f64> {
        use rand::Rng as _;
        let mut rng = crate::rng::rng(seed);
        let mut p = vec![0.0; self.n_params];
        for g in &self.groups {
            for v in &mut p[g.range.clone()] {
                *v = if g.name == "enc" {
                    1.0
                } else {
                    rng.random::<f64>() * std::f64::consts::TAU
                };
            }
        }
        p
    }
}
