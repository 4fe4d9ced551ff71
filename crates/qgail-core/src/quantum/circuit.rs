//! A validated circuit: gates over a flat parameter vector, the observables, the named
//! parameter groups, and the compiled block form the fast simulator runs.
//!
//! The compiled form (fused blocks scheduled into stages) is built by
//! [`super::kernels::compile`].

use std::ops::Range;

use super::gates::{Angle, Gate, Scale};
use super::kernels::compile::{compile, Schedule};
use super::kernels::product_terms::ProductTerms;
use super::observable::Observable;
use super::unitary::{unitarity_error, UNITARY_TOL};
use super::{QuantumError, MAX_QUBITS};

/// A named contiguous range of the flat parameter vector.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GroupRange {
    pub name: String,
    pub range: Range<usize>,
}

/// A circuit ready to simulate. Build it with [`Circuit::from_gates`] or, for the paper's
/// ansatz, [`crate::quantum::AnsatzConfig::build`].
#[derive(Clone, Debug)]
pub struct Circuit {
    n: usize,
    n_inputs: usize,
    n_params: usize,
    /// The gates as built (named: `rot`, `crx`, …).
    gates: Vec<Gate>,
    /// The same circuit on primitives ([`super::lower`]): what every simulator runs.
    prims: Vec<Gate>,
    observables: Vec<Observable>,
    groups: Vec<GroupRange>,
    pub(crate) sched: Schedule,
    /// `Some(d)` when every observable is diagonal: `d[k][x] = ⟨x|O_k|x⟩`.
    pub(crate) obs_diag: Option<Vec<Vec<f64>>>,
    /// The observables' Pauli supports, for the product-state kernel (product circuits only).
    pub(crate) product_terms: Option<ProductTerms>,
    /// Distinct for every circuit built (a clone keeps it: a circuit never changes after
    /// it is built), so that the kernels can recognise one across calls
    /// (`kernels::prepared_cache`).
    id: u64,
}

/// The next [`Circuit`]'s identity.
static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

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
            for a in g.angles() {
                check_angle(&a, i, n_inputs, n_params)?;
            }
            check_matrix(g, i)?;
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
        let dim = 1usize << n;
        let diagonal = observables.iter().all(Observable::is_diagonal);
        let prims = super::lower::lower_all(&gates);
        let sched = compile(n, &prims, diagonal);
        let obs_diag = diagonal.then(|| observables.iter().map(|o| o.diagonal(dim)).collect());
        let product_terms = sched
            .is_product()
            .then(|| ProductTerms::new(&observables, n));
        Ok(Self {
            n,
            n_inputs,
            n_params,
            gates,
            prims,
            observables,
            groups,
            sched,
            obs_diag,
            product_terms,
            id: NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        })
    }

    /// This circuit's identity (see the field).
    pub(crate) fn id(&self) -> u64 {
        self.id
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
    /// The gate list as built, in application order.
    pub fn gates(&self) -> &[Gate] {
        &self.gates
    }
    /// The gate list on primitives ([`super::lower`]), in application order: what the
    /// simulators, the parameter-shift rule and the noisy simulators run. A gate index of
    /// the shift rules and of the noisy simulators' per-gate channels is an index here.
    pub fn primitives(&self) -> &[Gate] {
        &self.prims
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

    /// The compiled stages the batch kernels run.
    pub(crate) fn schedule(&self) -> &Schedule {
        &self.sched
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

/// A constant unitary's entries are finite and it is unitary to [`UNITARY_TOL`].
fn check_matrix(g: &Gate, i: usize) -> Result<(), QuantumError> {
    let (m, d): (&[num_complex::Complex64], usize) = match g {
        Gate::Unitary1 { m, .. } => (m, 2),
        Gate::Unitary2 { m, .. } => (m, 4),
        _ => return Ok(()),
    };
    if m.iter().any(|v| !v.re.is_finite() || !v.im.is_finite()) {
        return Err(QuantumError::NonFinite {
            what: format!("an entry of the matrix of gate {i} (unitary)"),
        });
    }
    let e = unitarity_error(m, d);
    if e > UNITARY_TOL {
        return Err(QuantumError::Invalid(format!(
            "gate {i} (unitary): the matrix is not unitary (largest entry of |U†U − I| is {e:.3e}, above {UNITARY_TOL:e})"
        )));
    }
    Ok(())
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
        Angle::Param(p) | Angle::ParamTimes { param: p, .. } if p >= n_params => Err(bad_p(p)),
        Angle::ParamTimes { coef, .. } if !coef.is_finite() => Err(QuantumError::NonFinite {
            what: format!("coefficient of the angle of gate {i}"),
        }),
        Angle::Input { input, scale } => {
            if input >= n_inputs {
                return Err(QuantumError::Invalid(format!(
                    "gate {i} reads input {input} but there are {n_inputs}"
                )));
            }
            match scale {
                Scale::Param(p) | Scale::ParamTimes { param: p, .. } if p >= n_params => {
                    Err(bad_p(p))
                }
                Scale::ParamTimes { coef, .. } if !coef.is_finite() => {
                    Err(QuantumError::NonFinite {
                        what: format!("coefficient of the scale of gate {i}"),
                    })
                }
                Scale::Fixed(v) if !v.is_finite() => Err(QuantumError::NonFinite {
                    what: format!("scale of gate {i}"),
                }),
                _ => Ok(()),
            }
        }
        _ => Ok(()),
    }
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
