//! The paper's hardware-efficient ansatz with data re-uploading (eq 2–4, figure 2).
//!
//! A variational layer (eq 3) applies RX(ν_i1)·RY(ν_i2)·RZ(ν_i3) on every qubit i (RX first),
//! then the entangler. An encoding layer (eq 4) applies RY(λ_i1 s_i)·RZ(λ_i2 s_i) (RY first).
//!
//! Layer conventions, for `layers = L`:
//! - [`Convention::Paper`] (default, eq 2): `var, enc, var, enc, …, var` — L variational
//!   and L−1 encoding layers. Parameters: `(5L−2)n` with CZ/CNOT entanglers and
//!   `(6L−3)n` with circular ZZ (figure 2). With L = 1 the circuit never sees its input.
//! - [`Convention::EncodeFirst`]: `enc, var, enc, var, …, enc, var` — L encoding layers, one
//!   before each variational layer; `5Ln` parameters with CZ. Use it for L = 1 policies.
//!
//! Entanglers: parameter-free CZ or CNOT follow every variational layer (eq 3, the peer
//! scripts); trainable ZZ follow every variational layer except the last (figure 2's count).
//! `final_entangler` overrides whether the last variational layer carries one.
//!
//! Parameter vector layout (groups in this order, only non-empty ones exist):
//! `var` = [layer][qubit][x, y, z]; `ent` = [layer][pair]; `enc` = [layer][qubit][y, z].
//! With `freeze_lambda` the `enc` group is absent and every λ equals `lambda_value`.

use serde::{Deserialize, Serialize};

use super::circuit::{check_qubits, Circuit, GroupRange};
use super::gates::{Angle, Axis, Gate, Scale};
use super::observable::Observable;
use super::QuantumError;

/// Where the encoding layers go (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Convention {
    /// L variational layers with L−1 encoding layers between them (eq 2).
    #[default]
    Paper,
    /// An encoding layer before each of the L variational layers.
    EncodeFirst,
}

impl Convention {
    /// Both conventions, in the order the command line lists them.
    pub const ALL: [Self; 2] = [Self::Paper, Self::EncodeFirst];

    /// The name used in presets and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::EncodeFirst => "encode-first",
        }
    }
}

/// The entangling gate of a variational layer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EntanglerKind {
    #[default]
    Cz,
    Cnot,
    /// Trainable RZZ(θ) = exp(−iθ Z⊗Z/2), one parameter per pair.
    Zz,
}

/// Which qubit pairs are entangled.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Topology {
    /// (0,1), (1,2), …, (n−2, n−1).
    Linear,
    /// Linear plus (n−1, 0) when n ≥ 3.
    #[default]
    Circular,
    /// Every pair (i, j), i < j.
    Full,
}

impl Topology {
    /// The ordered pairs (control first for CNOT).
    pub fn pairs(self, n: usize) -> Vec<(usize, usize)> {
        let mut p: Vec<(usize, usize)> = match self {
            Topology::Full => (0..n)
                .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
                .collect(),
            _ => (0..n.saturating_sub(1)).map(|i| (i, i + 1)).collect(),
        };
        if self == Topology::Circular && n >= 3 {
            p.push((n - 1, 0));
        }
        p
    }
}

fn default_lambda() -> f64 {
    1.0
}

/// Configuration of the paper's ansatz. `build` validates it and returns the [`Circuit`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnsatzConfig {
    /// Number of qubits n (1 ≤ n ≤ 20); qubit i encodes input s_i.
    pub qubits: usize,
    /// Number of variational layers L.
    pub layers: usize,
    /// Placement of the encoding layers.
    #[serde(default)]
    pub convention: Convention,
    /// Entangling gate.
    #[serde(default)]
    pub entangler: EntanglerKind,
    /// Entangling pairs.
    #[serde(default)]
    pub topology: Topology,
    /// Whether the last variational layer has an entangler (default: yes for CZ/CNOT, no for ZZ).
    #[serde(default)]
    pub final_entangler: Option<bool>,
    /// Observables, one per entry of **h** (text form, see [`Observable::parse`]).
    pub observables: Vec<String>,
    /// Freeze the encoding scales λ ("fixing tuning parameters", figure 3).
    #[serde(default)]
    pub freeze_lambda: bool,
    /// Value of every frozen λ.
    #[serde(default = "default_lambda")]
    pub lambda_value: f64,
}

impl AnsatzConfig {
    /// A config with the defaults (paper convention, CZ ring) and one observable.
    pub fn new(qubits: usize, layers: usize, observable: &str) -> Self {
        Self {
            qubits,
            layers,
            convention: Convention::Paper,
            entangler: EntanglerKind::Cz,
            topology: Topology::Circular,
            final_entangler: None,
            observables: vec![observable.to_string()],
            freeze_lambda: false,
            lambda_value: 1.0,
        }
    }

    /// Number of encoding layers.
    pub fn encoding_layers(&self) -> usize {
        match self.convention {
            Convention::Paper => self.layers.saturating_sub(1),
            Convention::EncodeFirst => self.layers,
        }
    }

    /// Validate and build the circuit.
    pub fn build(&self) -> Result<Circuit, QuantumError> {
        let n = self.qubits;
        check_qubits(n)?;
        if self.layers == 0 {
            return Err(QuantumError::Layers(0));
        }
        if self.layers > 1000 {
            return Err(QuantumError::Invalid(format!(
                "layers = {} is unreasonably large (at most 1000)",
                self.layers
            )));
        }
        if !self.lambda_value.is_finite() {
            return Err(QuantumError::NonFinite {
                what: "lambda_value".into(),
            });
        }
        let observables = self
            .observables
            .iter()
            .map(|t| Observable::parse(t, n))
            .collect::<Result<Vec<_>, _>>()?;
        let l = self.layers;
        let l_enc = self.encoding_layers();
        let pairs = self.topology.pairs(n);
        let final_ent = self
            .final_entangler
            .unwrap_or(self.entangler != EntanglerKind::Zz);
        let ent_layers = (0..l).filter(|&k| k + 1 < l || final_ent).count();
        let n_var = 3 * n * l;
        let n_ent = if self.entangler == EntanglerKind::Zz {
            ent_layers * pairs.len()
        } else {
            0
        };
        let n_enc = if self.freeze_lambda { 0 } else { 2 * n * l_enc };
        let mut groups = Vec::new();
        let mut start = 0;
        for (name, len) in [("var", n_var), ("ent", n_ent), ("enc", n_enc)] {
            if len > 0 {
                groups.push(GroupRange {
                    name: name.into(),
                    range: start..start + len,
                });
                start += len;
            }
        }
        let (var0, ent0, enc0) = (0, n_var, n_var + n_ent);
        let mut gates = Vec::new();
        let (mut enc_layer, mut ent_layer) = (0, 0);
        let encode = |gates: &mut Vec<Gate>, e: usize| {
            for i in 0..n {
                for (k, axis) in [Axis::Y, Axis::Z].into_iter().enumerate() {
                    let scale = if self.freeze_lambda {
                        Scale::Fixed(self.lambda_value)
                    } else {
                        Scale::Param(enc0 + (e * n + i) * 2 + k)
                    };
                    gates.push(Gate::Rot {
                        axis,
                        q: i,
                        angle: Angle::Input { input: i, scale },
                    });
                }
            }
        };
        for layer in 0..l {
            if self.convention == Convention::EncodeFirst || layer > 0 {
                encode(&mut gates, enc_layer);
                enc_layer += 1;
            }
            for i in 0..n {
                for (k, axis) in [Axis::X, Axis::Y, Axis::Z].into_iter().enumerate() {
                    let p = var0 + (layer * n + i) * 3 + k;
                    gates.push(Gate::Rot {
                        axis,
                        q: i,
                        angle: Angle::Param(p),
                    });
                }
            }
            if layer + 1 < l || final_ent {
                for (j, &(a, b)) in pairs.iter().enumerate() {
                    gates.push(match self.entangler {
                        EntanglerKind::Cz => Gate::Cz(a, b),
                        EntanglerKind::Cnot => Gate::Cnot(a, b),
                        EntanglerKind::Zz => {
                            Gate::Rzz(a, b, Angle::Param(ent0 + ent_layer * pairs.len() + j))
                        }
                    });
                }
                ent_layer += 1;
            }
        }
        debug_assert_eq!(enc_layer, l_enc);
        Circuit::from_gates(n, n, start, gates, observables, groups)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_parameter_formulas() {
        for n in 3..7 {
            for l in 1..6 {
                let mut c = AnsatzConfig::new(n, l, "Z0");
                assert_eq!(
                    c.build().unwrap().num_params(),
                    (5 * l - 2) * n,
                    "CZ n={n} L={l}"
                );
                c.entangler = EntanglerKind::Zz;
                let circ = c.build().unwrap();
                assert_eq!(circ.num_params(), (6 * l - 3) * n, "ZZ n={n} L={l}");
                assert_eq!(circ.num_params_in("ent"), (l - 1) * n);
                assert_eq!(circ.num_params_in("var"), 3 * l * n);
                assert_eq!(circ.num_params_in("enc"), 2 * (l - 1) * n);
                c.convention = Convention::EncodeFirst;
                c.entangler = EntanglerKind::Cz;
                assert_eq!(c.build().unwrap().num_params(), 5 * l * n);
                c.freeze_lambda = true;
                let circ = c.build().unwrap();
                assert_eq!(circ.num_params(), 3 * l * n);
                assert!(circ.group("enc").is_none());
            }
        }
    }

    #[test]
    fn bad_configs_are_refused() {
        let e = AnsatzConfig::new(21, 2, "Z0")
            .build()
            .unwrap_err()
            .to_string();
        assert!(e.contains("32 MiB"), "{e}");
        assert!(AnsatzConfig::new(0, 2, "Z0").build().is_err());
        assert!(AnsatzConfig::new(4, 0, "Z0").build().is_err());
        assert!(AnsatzConfig::new(4, 2, "Z7").build().is_err());
    }
}
