//! The parameters a sensor task estimates and the weights of the bound `Tr(W F⁻¹)`.

use super::super::SensorError;

/// One physical parameter of the sensor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Param {
    /// The frequency ω of `H0 = (ω/2) Σ σ3` (eq 35).
    Omega,
    /// The noise rate: η of eq 34 (dephasing), γ+ of eq 37 (emission).
    Eta,
}

impl Param {
    /// Every parameter, in the order of the QFI matrix's rows.
    pub const ALL: [Param; 2] = [Param::Omega, Param::Eta];

    /// `omega` or `eta`.
    pub fn name(&self) -> &'static str {
        match self {
            Param::Omega => "omega",
            Param::Eta => "eta",
        }
    }
}

/// The set of estimated parameters (rows of the QFI matrix, in this order).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Params {
    /// ω alone: the paper's single-parameter sensor (eq 27–29).
    #[default]
    Omega,
    /// ω and η jointly (task ids with `-mp`).
    OmegaEta,
}

impl Params {
    /// Every set, in order.
    pub const ALL: [Params; 2] = [Params::Omega, Params::OmegaEta];

    /// The parameters, in the order of the QFI matrix.
    pub fn list(&self) -> &'static [Param] {
        match self {
            Params::Omega => &[Param::Omega],
            Params::OmegaEta => &[Param::Omega, Param::Eta],
        }
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.list().len()
    }

    /// Never empty.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// `omega` or `omega,eta`.
    pub fn name(&self) -> String {
        let names: Vec<&str> = self.list().iter().map(Param::name).collect();
        names.join(",")
    }

    /// From a comma-separated list (`omega`, `omega,eta`, in any order). Errors name the
    /// field `params` and the known parameters.
    pub fn parse(list: &str) -> Result<Self, SensorError> {
        let bad = |reason: String| SensorError::InvalidConfig {
            field: "params".into(),
            reason,
        };
        let mut seen = Vec::new();
        for part in list.split(',').map(str::trim) {
            let p = Param::ALL
                .iter()
                .find(|p| p.name() == part)
                .ok_or_else(|| {
                    bad(format!(
                        "unknown parameter `{part}` (known: omega, eta; e.g. omega,eta)"
                    ))
                })?;
            if seen.contains(p) {
                return Err(bad(format!("`{part}` is listed twice")));
            }
            seen.push(*p);
        }
        match (seen.contains(&Param::Omega), seen.contains(&Param::Eta)) {
            (true, false) => Ok(Params::Omega),
            (true, true) => Ok(Params::OmegaEta),
            _ => Err(bad(
                "the estimated parameters must include omega: `omega` or `omega,eta`".into(),
            )),
        }
    }

    /// The default weights `W = I` of `Tr(W F⁻¹)`: the sum of the two variance bounds.
    pub fn default_weights(&self) -> Vec<f64> {
        vec![1.0; self.len()]
    }

    /// Check diagonal weights `W = diag(w)` for this set: one finite `w_i > 0` per
    /// parameter (a zero weight would make the bound blind to that parameter).
    pub fn check_weights(&self, w: &[f64]) -> Result<(), SensorError> {
        let bad = |reason: String| SensorError::InvalidConfig {
            field: "weights".into(),
            reason,
        };
        if w.len() != self.len() {
            return Err(bad(format!(
                "expected {} weights (one per parameter of {}), got {}",
                self.len(),
                self.name(),
                w.len()
            )));
        }
        if let Some(v) = w.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
            return Err(bad(format!("every weight must be > 0 and finite, got {v}")));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_names_the_field_and_the_fix() {
        assert_eq!(Params::parse("omega").unwrap(), Params::Omega);
        assert_eq!(Params::parse("omega,eta").unwrap(), Params::OmegaEta);
        assert_eq!(Params::parse("eta, omega").unwrap(), Params::OmegaEta);
        assert_eq!(Params::OmegaEta.name(), "omega,eta");
        for (list, says) in [
            ("omega,phi", "unknown parameter `phi`"),
            ("omega,omega", "listed twice"),
            ("eta", "must include omega"),
        ] {
            let e = Params::parse(list).unwrap_err().to_string();
            assert!(e.contains("`params`") && e.contains(says), "{list}: {e}");
        }
        assert!(Params::OmegaEta.check_weights(&[1.0, 2.0]).is_ok());
        let e = Params::OmegaEta.check_weights(&[1.0]).unwrap_err();
        assert!(e.to_string().contains("`weights`"));
        assert!(Params::OmegaEta.check_weights(&[1.0, 0.0]).is_err());
        assert!(Params::OmegaEta.check_weights(&[1.0, f64::NAN]).is_err());
    }
}
