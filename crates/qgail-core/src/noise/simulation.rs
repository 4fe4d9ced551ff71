//! How a noisy circuit is simulated: exact density matrix or Monte-Carlo trajectories,
//! optionally with finite shots, and the seed of every random draw.
//!
//! Text form of the method (for a CLI flag): `density-matrix` (or `dm`) or
//! `trajectories:T` with T ≥ 2.

use std::fmt;

use super::NoiseError;

/// The simulation method.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Evolve ρ exactly (16·4ⁿ bytes per row, n ≤ [`super::MAX_DENSITY_QUBITS`]).
    DensityMatrix,
    /// Average T ≥ 2 pure-state trajectories (16·2ⁿ bytes each).
    Trajectories(u64),
}

/// A validated simulation setting. Build with [`Simulation::density_matrix`] or
/// [`Simulation::trajectories`], then [`Simulation::with_shots`] / [`Simulation::with_seed`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Simulation {
    method: Method,
    shots: Option<u64>,
    seed: u64,
}

impl Simulation {
    /// Exact density matrix, exact expectations, seed 0.
    pub fn density_matrix() -> Self {
        Self {
            method: Method::DensityMatrix,
            shots: None,
            seed: 0,
        }
    }

    /// `count` ≥ 2 trajectories per input row (two are needed for an error bar).
    pub fn trajectories(count: u64) -> Result<Self, NoiseError> {
        Self::density_matrix().with_method(Method::Trajectories(count))
    }

    /// The same setting with another method (validated).
    pub fn with_method(self, method: Method) -> Result<Self, NoiseError> {
        if let Method::Trajectories(t) = method {
            if t < 2 {
                return Err(NoiseError::Invalid(format!(
                    "trajectories = {t}: at least 2 are needed (their spread is the error bar)"
                )));
            }
            if t > MAX_TRAJECTORIES {
                return Err(NoiseError::Invalid(format!(
                    "trajectories = {t}: at most {MAX_TRAJECTORIES} (use the density matrix for the exact value)"
                )));
            }
        }
        Ok(Self { method, ..self })
    }

    /// Estimate every expectation from `shots` ≥ 1 measurements per measurement basis.
    /// With trajectories, shot s is drawn from trajectory s mod T (T = shots gives every
    /// shot its own noise realisation, as on hardware; T > shots runs only `shots`).
    pub fn with_shots(self, shots: u64) -> Result<Self, NoiseError> {
        if shots == 0 {
            return Err(NoiseError::Invalid("shots must be at least 1".into()));
        }
        if shots > crate::quantum::shots::MAX_SHOTS {
            return Err(NoiseError::Invalid(format!(
                "shots = {shots} is above the limit of {} shots per expectation (the circuit's own limit); average runs with different seeds for more",
                crate::quantum::shots::MAX_SHOTS
            )));
        }
        Ok(Self {
            shots: Some(shots),
            ..self
        })
    }

    /// The seed of trajectories and shots (results depend on it, not on thread counts).
    pub fn with_seed(self, seed: u64) -> Self {
        Self { seed, ..self }
    }

    pub fn method(&self) -> Method {
        self.method
    }
    pub fn shots(&self) -> Option<u64> {
        self.shots
    }
    pub fn seed(&self) -> u64 {
        self.seed
    }
}

impl Method {
    /// Parse `density-matrix`, `dm` or `trajectories:T`.
    pub fn parse(text: &str) -> Result<Self, NoiseError> {
        let bad = |why: &str| NoiseError::Simulation {
            text: text.to_string(),
            why: why.to_string(),
        };
        let t = text.trim();
        if t == "density-matrix" || t == "dm" {
            return Ok(Method::DensityMatrix);
        }
        let Some(count) = t.strip_prefix("trajectories:") else {
            return Err(bad("expected `density-matrix` or `trajectories:T`"));
        };
        let count: u64 = count
            .trim()
            .parse()
            .map_err(|_| bad("the trajectory count T is not a whole number"))?;
        if count < 2 {
            return Err(bad("the trajectory count T must be at least 2"));
        }
        if count > MAX_TRAJECTORIES {
            return Err(bad(&format!(
                "the trajectory count T must be at most {MAX_TRAJECTORIES} (its standard error is then far below any shot noise); use `density-matrix` for the exact value"
            )));
        }
        Ok(Method::Trajectories(count))
    }
}

/// The largest trajectory count `trajectories:T` accepts: each trajectory keeps its own
/// state vector and random stream per sample.
pub const MAX_TRAJECTORIES: u64 = 1_000_000;

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Method::DensityMatrix => f.write_str("density-matrix"),
            Method::Trajectories(t) => write!(f, "trajectories:{t}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn methods_parse_and_validate() {
        assert_eq!(Method::parse("dm").unwrap(), Method::DensityMatrix);
        let m = Method::parse("trajectories:500").unwrap();
        assert_eq!(m, Method::Trajectories(500));
        assert_eq!(Method::parse(&m.to_string()).unwrap(), m);
        for bad in ["trajectories:1", "trajectories:x", "exact", ""] {
            assert!(Method::parse(bad).is_err(), "{bad}");
        }
        assert!(Simulation::trajectories(1).is_err());
        assert!(Simulation::density_matrix().with_shots(0).is_err());
        // Bounded before any work: far more trajectories or shots than any use needs.
        let e = Method::parse("trajectories:10000000000")
            .unwrap_err()
            .to_string();
        assert!(e.contains("at most 1000000"), "{e}");
        let e = Simulation::density_matrix()
            .with_shots(1_000_000_000_000)
            .unwrap_err()
            .to_string();
        assert!(e.contains("above the limit of 100000000"), "{e}");
        assert!(Simulation::trajectories(MAX_TRAJECTORIES + 1).is_err());
        let s = Simulation::trajectories(8)
            .unwrap()
            .with_shots(100)
            .unwrap()
            .with_seed(3);
        assert_eq!(
            (s.method(), s.shots(), s.seed()),
            (Method::Trajectories(8), Some(100), 3)
        );
    }
}
