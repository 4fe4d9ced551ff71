//! The JSON/TOML circuit description read by `qgail circuit eval` (documented in
//! `docs/circuit-spec.md`). Either the paper's ansatz (`layers` and friends) or an
//! explicit `gates` list, plus observables, parameter values and one or more inputs.

use std::path::Path;

use serde::Deserialize;

use super::ansatz::{AnsatzConfig, Convention, EntanglerKind, Topology};
use super::circuit::Circuit;
use super::observable::Observable;
pub use super::spec_gate::AngleSpec;
use super::QuantumError;

/// One gate of an explicit gate list.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GateSpec {
    /// `rx`, `ry`, `rz`, `p` (or `phase`, `u1`: PennyLane's `PhaseShift`), `rot`, `h`, `x`,
    /// `y`, `z`, `s`, `sdg`, `t`, `tdg`, `cz`, `cnot` (or `cx`), `rzz`, `rxx`, `ryy`, `crx`,
    /// `cry`, `crz`, `unitary`.
    pub gate: String,
    /// One qubit, or two for the two-qubit gates (control first for `cnot` and `cr*`).
    pub qubits: Vec<usize>,
    /// Constant angle.
    pub angle: Option<f64>,
    /// Trainable angle `params[param]`, or with `input`, the trainable scale λ.
    pub param: Option<usize>,
    /// Encoded angle `λ · inputs[input]`.
    pub input: Option<usize>,
    /// Fixed scale λ of an encoded angle (default 1).
    pub scale: Option<f64>,
    /// `rot`: its three angles φ, θ, ω (`Rot(φ, θ, ω) = RZ(ω)·RY(θ)·RZ(φ)`), each given as
    /// one gate's angle is.
    pub angles: Option<Vec<AngleSpec>>,
    /// `unitary`: the 2×2 or 4×4 matrix, rows of `[re, im]` entries (for two qubits,
    /// indexed by `2·bit(qubits[0]) + bit(qubits[1])`, PennyLane's `QubitUnitary` order).
    pub matrix: Option<Vec<Vec<[f64; 2]>>>,
}

/// A circuit description with values to evaluate.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CircuitSpec {
    pub qubits: usize,
    /// Ansatz form: number of variational layers L.
    pub layers: Option<usize>,
    pub convention: Option<Convention>,
    pub entangler: Option<EntanglerKind>,
    pub topology: Option<Topology>,
    pub final_entangler: Option<bool>,
    pub freeze_lambda: Option<bool>,
    pub lambda_value: Option<f64>,
    /// Gate-list form.
    pub gates: Option<Vec<GateSpec>>,
    /// Gate-list form: parameter count (default: 1 + the largest index used).
    pub num_params: Option<usize>,
    /// Gate-list form: input length (default: 1 + the largest input index used).
    pub num_inputs: Option<usize>,
    /// Pauli-string observables (text form).
    pub observables: Vec<String>,
    /// Parameter values; if absent they are drawn with `params_seed`.
    pub params: Option<Vec<f64>>,
    /// Seed for drawn parameters (default 0).
    pub params_seed: Option<u64>,
    /// One row per sample.
    #[serde(default)]
    pub inputs: Vec<Vec<f64>>,
}

/// A built spec: the circuit, its parameters and the inputs (row-major `[B, n_inputs]`).
pub struct Loaded {
    pub circuit: Circuit,
    pub params: Vec<f64>,
    pub inputs: Vec<f64>,
    pub batch: usize,
}

/// Check a size from the spec against the memory budget ([`crate::limits`]).
fn limit(field: &str, count: f64, each: usize) -> Result<(), QuantumError> {
    crate::limits::check_alloc(field, count, each)
        .map(|_| ())
        .map_err(|e| QuantumError::Invalid(e.to_string()))
}

impl CircuitSpec {
    /// Read a `.json` or `.toml` file (by extension; anything else is tried as TOML).
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let is_json = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        Self::parse(&text, is_json).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
    }

    /// Parse the text of a spec; errors are one line.
    pub fn parse(text: &str, json: bool) -> Result<Self, String> {
        if json {
            serde_json::from_str(text).map_err(|e| e.to_string())
        } else {
            toml::from_str(text).map_err(|e: toml::de::Error| {
                let line = e
                    .span()
                    .map(|s| text[..s.start.min(text.len())].lines().count().max(1));
                let msg = e.message().replace('\n', " ");
                match line {
                    Some(l) => format!("line {l}: {msg}"),
                    None => msg,
                }
            })
        }
    }

    /// Validate and build.
    pub fn build(&self) -> Result<Loaded, QuantumError> {
        let circuit = match &self.gates {
            Some(gates) => {
                if self.layers.is_some() {
                    return Err(QuantumError::Invalid(
                        "give either `layers` (ansatz) or `gates`, not both".into(),
                    ));
                }
                self.build_gates(gates)?
            }
            None => {
                let layers = self.layers.ok_or_else(|| {
                    QuantumError::Invalid(
                        "missing field `layers` (or an explicit `gates` list)".into(),
                    )
                })?;
                AnsatzConfig {
                    qubits: self.qubits,
                    layers,
                    convention: self.convention.unwrap_or_default(),
                    entangler: self.entangler.unwrap_or_default(),
                    topology: self.topology.unwrap_or_default(),
                    final_entangler: self.final_entangler,
                    observables: self.observables.clone(),
                    freeze_lambda: self.freeze_lambda.unwrap_or(false),
                    lambda_value: self.lambda_value.unwrap_or(1.0),
                }
                .build()?
            }
        };
        // What evaluating one row allocates: a diagonal per observable over the 2^n basis
        // states, and the Jacobian (a gradient row per observable).
        let (n_obs, np) = (circuit.observables().len(), circuit.num_params());
        let states = n_obs as f64 * 2f64.powi(circuit.num_qubits() as i32);
        limit("observables × 2^qubits (observable diagonals)", states, 8)?;
        limit(
            "observables × parameters (the Jacobian)",
            n_obs as f64 * np.max(1) as f64,
            8,
        )?;
        let params = match &self.params {
            Some(p) => p.clone(),
            None => circuit.init_params(self.params_seed.unwrap_or(0)),
        };
        let ni = circuit.num_inputs();
        for (i, row) in self.inputs.iter().enumerate() {
            if row.len() != ni {
                return Err(QuantumError::Invalid(format!(
                    "inputs[{i}] has {} values but the circuit reads {ni}",
                    row.len()
                )));
            }
        }
        let mut inputs: Vec<f64> = self.inputs.iter().flatten().copied().collect();
        let mut batch = self.inputs.len();
        if ni == 0 {
            batch = 1;
            inputs.clear();
        } else if batch == 0 {
            return Err(QuantumError::Invalid(format!(
                "missing `inputs`: give at least one row of {ni} values"
            )));
        }
        circuit.check_call(&inputs, &params)?;
        Ok(Loaded {
            circuit,
            params,
            inputs,
            batch,
        })
    }

    fn build_gates(&self, specs: &[GateSpec]) -> Result<Circuit, QuantumError> {
        let n = self.qubits;
        super::circuit::check_qubits(n)?;
        let mut gates = Vec::new();
        let (mut np, mut ni) = (0, 0);
        for (i, g) in specs.iter().enumerate() {
            let g = super::spec_gate::gate(g, &mut np, &mut ni)
                .map_err(|m| QuantumError::Invalid(format!("gates[{i}]: {m}")))?;
            gates.push(g);
        }
        let np = match self.num_params {
            Some(p) if p < np => {
                return Err(QuantumError::Invalid(format!(
                    "num_params = {p} but the gates use parameter {}",
                    np - 1
                )))
            }
            Some(p) => p,
            None => np,
        };
        let ni = match self.num_inputs {
            Some(v) if v < ni => {
                return Err(QuantumError::Invalid(format!(
                    "num_inputs = {v} but the gates read input {}",
                    ni - 1
                )))
            }
            Some(v) => v,
            None => ni,
        };
        limit(
            "the parameter count (1 + the largest `param`, or `num_params`)",
            np as f64,
            8,
        )?;
        limit(
            "the input length (1 + the largest `input`, or `num_inputs`)",
            ni as f64,
            8,
        )?;
        let obs = self
            .observables
            .iter()
            .map(|t| Observable::parse(t, n))
            .collect::<Result<Vec<_>, _>>()?;
        Circuit::from_gates(n, ni, np, gates, obs, Vec::new())
    }
}
