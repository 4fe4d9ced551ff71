//! Training under noise: the keys `policy.noise`, `policy.noise_method`,
//! `policy.noise_trajectories` and `policy.shots` checked together, and the
//! [`NoisyDevice`] they describe (paper appendix E: train on a classical computer, then on
//! a noisy device).

use super::checks::bad;
use super::{ConfigError, NoiseMethod, PolicyConfig, PolicyKind};
use crate::noise::op::{NoisyDevice, NoisyGradient};
use crate::noise::{Method, NoiseModel, Simulation, MAX_DENSITY_QUBITS};

impl PolicyConfig {
    /// Whether the policy's circuit runs under a noise model (`policy.noise` other than
    /// `none`; a model that does not parse counts as noisy, and validation refuses it).
    pub fn is_noisy(&self) -> bool {
        !NoiseModel::parse(&self.noise).is_ok_and(|m| m.is_ideal())
    }

    /// The noise model of `policy.noise` (`none` when not noisy).
    pub fn noise_model(&self) -> Result<NoiseModel, ConfigError> {
        NoiseModel::parse(&self.noise).map_err(|e| ConfigError::Invalid {
            key: "policy.noise".into(),
            reason: e.to_string(),
        })
    }

    /// The checks of the noise keys (called by [`PolicyConfig::validate`]).
    pub(super) fn validate_noise(&self, prefix: &str, obs_dim: usize) -> Result<(), ConfigError> {
        let key = |k: &str| format!("{prefix}{k}");
        let model = NoiseModel::parse(&self.noise).map_err(|e| ConfigError::Invalid {
            key: key("noise"),
            reason: e.to_string(),
        })?;
        let parameter_shift = self.noise_method == NoiseMethod::ParameterShift;
        if model.is_ideal() {
            if parameter_shift {
                return bad(
                    &key("noise_method"),
                    format!("chooses the gradient under {}, which is `none`: set a noise model, or use {} for noiseless circuits", key("noise"), key("grad_method")),
                );
            }
            if self.noise_trajectories > 0 {
                return bad(
                    &key("noise_trajectories"),
                    format!(
                        "simulates the noisy circuit, but {} is `none`",
                        key("noise")
                    ),
                );
            }
            return Ok(());
        }
        if self.kind == PolicyKind::Mlp {
            return bad(
                &key("noise"),
                "the mlp policy has no circuit to run on a noisy device (use kind = \"qc\" or \"cqc\")".into(),
            );
        }
        if self.grad_method != super::CircuitGradient::Adjoint {
            return bad(
                &key("grad_method"),
                format!("is the noiseless circuit's gradient; under {} the gradient is {} (`density-matrix` or `parameter-shift`)", key("noise"), key("noise_method")),
            );
        }
        if !parameter_shift && self.shots > 0 {
            return bad(
                &key("shots"),
                format!(
                    "{} = \"density-matrix\" is the exact gradient of exact expectations; shot estimates need {} = \"parameter-shift\"",
                    key("noise_method"),
                    key("noise_method")
                ),
            );
        }
        if !parameter_shift && self.noise_trajectories > 0 {
            return bad(
                &key("noise_trajectories"),
                format!("trajectories estimate expectations; the exact {} = \"density-matrix\" cannot use them (set it to \"parameter-shift\")", key("noise_method")),
            );
        }
        if self.noise_trajectories == 1 || self.noise_trajectories > crate::noise::MAX_TRAJECTORIES
        {
            return bad(
                &key("noise_trajectories"),
                format!(
                    "must be 0 (the density matrix) or in 2..={}, got {}",
                    crate::noise::MAX_TRAJECTORIES,
                    self.noise_trajectories
                ),
            );
        }
        let qubits = if self.qubits == 0 {
            obs_dim
        } else {
            self.qubits
        };
        if self.noise_trajectories == 0 && qubits > MAX_DENSITY_QUBITS {
            return bad(
                &key("noise"),
                format!(
                    "the density matrix of {qubits} qubits is above the limit of {MAX_DENSITY_QUBITS} qubits; use {} = \"parameter-shift\" with {} ≥ 2",
                    key("noise_method"),
                    key("noise_trajectories")
                ),
            );
        }
        Ok(())
    }

    /// The device of a noisy policy (`None` without noise); `seed` seeds its shots and
    /// trajectories.
    pub fn noisy_device(&self, seed: u64) -> Result<Option<NoisyDevice>, ConfigError> {
        let model = self.noise_model()?;
        if model.is_ideal() {
            return Ok(None);
        }
        let invalid = |k: &str, e: String| ConfigError::Invalid {
            key: format!("policy.{k}"),
            reason: e,
        };
        let mut sim = Simulation::density_matrix().with_seed(seed);
        if self.noise_trajectories > 0 {
            sim = sim
                .with_method(Method::Trajectories(self.noise_trajectories))
                .map_err(|e| invalid("noise_trajectories", e.to_string()))?;
        }
        if self.shots > 0 {
            sim = sim
                .with_shots(self.shots as u64)
                .map_err(|e| invalid("shots", e.to_string()))?;
        }
        let gradient = match self.noise_method {
            NoiseMethod::DensityMatrix => NoisyGradient::DensityMatrix,
            NoiseMethod::ParameterShift => NoisyGradient::ParameterShift,
        };
        NoisyDevice::new(model, sim, gradient)
            .map(Some)
            .map_err(|e| invalid("noise_method", e))
    }
}

#[cfg(test)]
mod tests {
    use super::super::GailConfig;

    fn err(sets: &[&str]) -> String {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        GailConfig::from_toml_str("", "t", &sets)
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn noise_keys_are_refused_naming_the_key() {
        let starts = |sets: &[&str], key: &str| {
            let e = err(sets);
            assert!(
                e.starts_with(&format!("config key `{key}`")),
                "{sets:?}: {e}"
            );
            assert!(!e.contains('\n'));
        };
        starts(&["policy.noise=depolarizing:2"], "policy.noise");
        starts(
            &["policy.noise=depolarizing:0.01", "policy.kind=mlp"],
            "policy.noise",
        );
        starts(
            &["policy.noise_method=parameter-shift"],
            "policy.noise_method",
        );
        starts(
            &["policy.noise_trajectories=10"],
            "policy.noise_trajectories",
        );
        starts(
            &["policy.noise=depolarizing:0.01", "policy.shots=100"],
            "policy.shots",
        );
        starts(
            &[
                "policy.noise=depolarizing:0.01",
                "policy.grad_method=param-shift",
            ],
            "policy.grad_method",
        );
        starts(
            &[
                "policy.noise=depolarizing:0.01",
                "policy.noise_method=parameter-shift",
                "policy.noise_trajectories=1",
            ],
            "policy.noise_trajectories",
        );
        starts(
            &[
                "policy.noise=depolarizing:0.01",
                "policy.kind=cqc",
                "policy.qubits=11",
                "policy.observables=[\"Z0\"]",
            ],
            "policy.noise",
        );
    }

    #[test]
    fn valid_combinations_build_their_device() {
        let cfg = |sets: &[&str]| {
            let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
            GailConfig::from_toml_str("", "t", &sets).unwrap()
        };
        assert!(cfg(&[]).policy.noisy_device(0).unwrap().is_none());
        assert!(cfg(&["policy.noise=none"])
            .policy
            .noisy_device(0)
            .unwrap()
            .is_none());
        let c = cfg(&[
            "policy.noise=depolarizing:0.01,readout:0.02",
            "policy.noise_method=parameter-shift",
            "policy.shots=100",
            "policy.noise_trajectories=8",
        ]);
        let d = c.policy.noisy_device(3).unwrap().unwrap();
        assert_eq!(d.sim.shots(), Some(100));
        assert_eq!(d.sim.method(), crate::noise::Method::Trajectories(8));
        let c = cfg(&["policy.noise=amplitude-damping:0.01"]);
        let d = c.policy.noisy_device(3).unwrap().unwrap();
        assert_eq!(d.gradient, crate::noise::op::NoisyGradient::DensityMatrix);
    }
}
