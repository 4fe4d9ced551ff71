//! The noise model: depolarizing and amplitude-damping channels after every gate (one rate
//! for one-qubit gates, one for two-qubit gates) and symmetric readout bit flips.
//!
//! Text form (the CLI's `--noise`), documented in `docs/noise.md`:
//!
//! ```text
//! model := "none" | item ("," item)*
//! item  := "depolarizing:" rates | "amplitude-damping:" rates | "readout:" rate
//! rates := rate | rate "/" rate        (one-qubit gates / two-qubit gates)
//! rate  := a decimal number in [0, 1]
//! ```
//!
//! Each kind appears at most once, in any order; a single rate applies to both gate kinds.

use std::fmt;
use std::str::FromStr;

use super::NoiseError;

/// A channel's rate after one-qubit gates and after two-qubit gates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Rates {
    pub one_qubit: f64,
    pub two_qubit: f64,
}

impl Rates {
    /// The same rate after every gate.
    pub fn uniform(p: f64) -> Self {
        Self {
            one_qubit: p,
            two_qubit: p,
        }
    }

    /// The rate after a gate on `arity` qubits.
    pub fn for_arity(&self, arity: usize) -> f64 {
        if arity == 1 {
            self.one_qubit
        } else {
            self.two_qubit
        }
    }

    fn is_zero(&self) -> bool {
        self.one_qubit == 0.0 && self.two_qubit == 0.0
    }
}

/// A validated noise model (see the module docs and `notes.md` for the channels).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoiseModel {
    depolarizing: Rates,
    damping: Rates,
    readout: f64,
}

fn check_rate(field: &str, v: f64) -> Result<(), NoiseError> {
    if !(0.0..=1.0).contains(&v) {
        return Err(NoiseError::Rate {
            field: field.into(),
            value: v,
        });
    }
    Ok(())
}

impl NoiseModel {
    /// Validate: every rate must lie in [0, 1] (NaN is refused).
    pub fn new(depolarizing: Rates, damping: Rates, readout: f64) -> Result<Self, NoiseError> {
        check_rate(
            "depolarizing rate after one-qubit gates",
            depolarizing.one_qubit,
        )?;
        check_rate(
            "depolarizing rate after two-qubit gates",
            depolarizing.two_qubit,
        )?;
        check_rate(
            "amplitude-damping rate after one-qubit gates",
            damping.one_qubit,
        )?;
        check_rate(
            "amplitude-damping rate after two-qubit gates",
            damping.two_qubit,
        )?;
        check_rate("readout bit-flip rate", readout)?;
        Ok(Self {
            depolarizing,
            damping,
            readout,
        })
    }

    /// No noise at all.
    pub fn ideal() -> Self {
        Self::default()
    }

    /// Depolarizing rates p: ρ ↦ (1 − p) ρ + p Tr_g(ρ) ⊗ I/d on the gate's qubits.
    pub fn depolarizing(&self) -> Rates {
        self.depolarizing
    }
    /// Amplitude-damping rates γ (|1⟩ decays to |0⟩ with probability γ on each gate qubit).
    pub fn damping(&self) -> Rates {
        self.damping
    }
    /// Probability r that a measured bit is flipped.
    pub fn readout(&self) -> f64 {
        self.readout
    }
    /// True when no channel acts after any gate (readout may still flip bits).
    pub fn gates_are_ideal(&self) -> bool {
        self.depolarizing.is_zero() && self.damping.is_zero()
    }
    /// True when the model changes nothing.
    pub fn is_ideal(&self) -> bool {
        self.gates_are_ideal() && self.readout == 0.0
    }

    /// Parse the text form (module docs). Errors name the offending item and field.
    pub fn parse(text: &str) -> Result<Self, NoiseError> {
        let bad = |why: String| NoiseError::Parse {
            text: text.to_string(),
            why,
        };
        let t = text.trim();
        if t.eq_ignore_ascii_case("none") {
            return Ok(Self::ideal());
        }
        let (mut depol, mut damp, mut readout) = (None, None, None);
        for item in t.split(',') {
            let item = item.trim();
            let Some((kind, value)) = item.split_once(':') else {
                return Err(bad(format!(
                    "item `{item}` needs the form KIND:RATE (kinds: depolarizing, amplitude-damping, readout)"
                )));
            };
            let (kind, value) = (kind.trim(), value.trim());
            let slot = match kind {
                "depolarizing" => &mut depol,
                "amplitude-damping" => &mut damp,
                "readout" => &mut readout,
                _ => {
                    return Err(bad(format!(
                        "unknown noise kind `{kind}` (expected depolarizing, amplitude-damping or readout)"
                    )))
                }
            };
            if slot.is_some() {
                return Err(bad(format!("`{kind}` is given twice")));
            }
            let rates = match value.split_once('/') {
                Some((a, b)) if kind != "readout" => Rates {
                    one_qubit: parse_rate(kind, "one-qubit gates", a).map_err(&bad)?,
                    two_qubit: parse_rate(kind, "two-qubit gates", b).map_err(&bad)?,
                },
                Some(_) => {
                    return Err(bad(
                        "`readout` takes one rate (it does not depend on the gate)".into(),
                    ))
                }
                None => Rates::uniform(parse_rate(kind, "all gates", value).map_err(&bad)?),
            };
            *slot = Some(rates);
        }
        Ok(Self {
            depolarizing: depol.unwrap_or_default(),
            damping: damp.unwrap_or_default(),
            readout: readout.map_or(0.0, |r| r.one_qubit),
        })
    }
}

fn parse_rate(kind: &str, which: &str, text: &str) -> Result<f64, String> {
    let text = text.trim();
    let v: f64 = text
        .parse()
        .map_err(|_| format!("{kind} rate `{text}` ({which}) is not a number"))?;
    if !(0.0..=1.0).contains(&v) {
        return Err(format!("{kind} rate {text} ({which}) is outside [0, 1]"));
    }
    Ok(v)
}

impl FromStr for NoiseModel {
    type Err = NoiseError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::parse(s)
    }
}

/// The canonical text form; it parses back to the same model.
impl fmt::Display for NoiseModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_ideal() {
            return f.write_str("none");
        }
        let mut items = Vec::new();
        for (kind, r) in [
            ("depolarizing", self.depolarizing),
            ("amplitude-damping", self.damping),
        ] {
            if r.is_zero() {
                continue;
            }
            items.push(if r.one_qubit == r.two_qubit {
                format!("{kind}:{}", r.one_qubit)
            } else {
                format!("{kind}:{}/{}", r.one_qubit, r.two_qubit)
            });
        }
        if self.readout != 0.0 {
            items.push(format!("readout:{}", self.readout));
        }
        f.write_str(&items.join(","))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_cli_forms() {
        let m = NoiseModel::parse("depolarizing:0.01").unwrap();
        assert_eq!(m.depolarizing(), Rates::uniform(0.01));
        assert_eq!(m.damping(), Rates::default());
        let m =
            NoiseModel::parse(" readout:0.02 , depolarizing:0.001/0.01,amplitude-damping:0.005")
                .unwrap();
        assert_eq!(m.depolarizing().one_qubit, 0.001);
        assert_eq!(m.depolarizing().two_qubit, 0.01);
        assert_eq!(m.damping(), Rates::uniform(0.005));
        assert_eq!(m.readout(), 0.02);
        assert_eq!(NoiseModel::parse(&m.to_string()).unwrap(), m);
        assert!(NoiseModel::parse("none").unwrap().is_ideal());
        assert_eq!(NoiseModel::ideal().to_string(), "none");
    }

    #[test]
    fn errors_name_the_bad_field() {
        let err = |t: &str| NoiseModel::parse(t).unwrap_err().to_string();
        assert!(
            err("depolarizing:1.5").contains("depolarizing rate 1.5 (all gates) is outside [0, 1]")
        );
        assert!(err("depolarizing:0.1/x").contains("`x` (two-qubit gates) is not a number"));
        assert!(err("dephasing:0.1").contains("unknown noise kind `dephasing`"));
        assert!(err("readout:0.1/0.2").contains("`readout` takes one rate"));
        assert!(err("readout:0.1,readout:0.2").contains("given twice"));
        assert!(err("").contains("KIND:RATE"));
        assert!(err("depolarizing:NaN").contains("outside [0, 1]"));
        let e = NoiseModel::new(Rates::uniform(0.1), Rates::uniform(-0.1), 0.0).unwrap_err();
        assert!(e
            .to_string()
            .contains("amplitude-damping rate after one-qubit gates"));
    }
}
