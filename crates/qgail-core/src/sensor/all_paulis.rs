//! The paper's one-qubit sensor with all three Pauli controls, whatever its noise: eq 35's
//! `H = ω0/2 σ3 + Σ_{i=1..3} μ_i σ_i` also under spontaneous emission (eq 37), where the
//! preset keeps σ1 and σ2 only (section 5.2: "it is not necessary to apply the Pauli-Z
//! control"). Under dephasing it is the preset itself. It is a [`ControlTask`], so GRAPE
//! runs on it unchanged; comparing its optimum with the preset's tests that sentence.

use super::dynamics::Dynamics;
use super::lindblad::LindbladModel;
use super::presets::{pauli, SensorConfig};
use super::task::ControlTask;
use super::SensorError;

/// A checked one-qubit sensor with the controls σ1, σ2, σ3 (see the module).
#[derive(Clone, Debug, PartialEq)]
pub struct AllPaulis {
    cfg: SensorConfig,
}

impl AllPaulis {
    /// Check `cfg` ([`SensorConfig::validate`]; errors name the field) and add the controls
    /// its noise leaves out.
    pub fn new(cfg: SensorConfig) -> Result<Self, SensorError> {
        cfg.validate()?;
        Ok(Self { cfg })
    }

    /// The one-qubit task the controls were added to.
    pub fn config(&self) -> &SensorConfig {
        &self.cfg
    }

    /// The control names, one per column of a control sequence.
    pub fn control_names(&self) -> [&'static str; 3] {
        ["mu_x", "mu_y", "mu_z"]
    }
}

impl ControlTask for AllPaulis {
    /// The preset's model (drift, `∂ωH = σ3/2`, its noise) with the controls σ1, σ2, σ3.
    fn model(&self) -> LindbladModel {
        let mut m = self.cfg.model();
        m.controls = pauli().to_vec();
        m
    }
    fn dynamics(&self) -> Result<Dynamics, SensorError> {
        Dynamics::new(&self.model(), &self.cfg.probe(), self.cfg.dt)
    }
    fn steps(&self) -> Result<usize, SensorError> {
        self.cfg.steps()
    }
    fn n_controls(&self) -> usize {
        3
    }
    fn bound(&self) -> Option<f64> {
        self.cfg.bound
    }
    fn noiseless_limit(&self) -> f64 {
        self.cfg.noiseless_limit()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor::presets::Noise;
    use crate::sensor::{final_qfi, grape, GrapeOptions};

    fn few() -> GrapeOptions {
        GrapeOptions {
            restarts: 2,
            ..GrapeOptions::default()
        }
    }

    #[test]
    fn refuses_what_the_preset_refuses() {
        let mut cfg = SensorConfig::with_noise(Noise::emission());
        cfg.probe_bloch = [1.0, 1.0, 0.0];
        let e = AllPaulis::new(cfg).unwrap_err();
        assert!(e.to_string().contains("probe_bloch"), "{e}");
    }

    #[test]
    fn under_dephasing_it_is_the_preset() {
        let cfg = SensorConfig::default();
        let all = AllPaulis::new(cfg.clone()).unwrap();
        let (a, b) = (all.model(), cfg.model());
        assert_eq!((a.controls, a.h0, a.dh0), (b.controls, b.h0, b.dh0));
        let controls: Vec<Vec<f64>> = (0..50)
            .map(|k| vec![0.3 * (k as f64).sin(), -0.2, 0.1 * k as f64 / 50.0])
            .collect();
        let (a, b) = (
            final_qfi(&all, &controls).unwrap(),
            final_qfi(&cfg, &controls).unwrap(),
        );
        assert!((a - b).abs() <= 1e-12 * b, "{a} {b}");
    }

    /// Noiseless (γ+ = γ− = 0), T = 5: the QFI of a pure state is `4 Var(∂ωH_eff)`, at most
    /// `(λmax − λmin)² T²` of the accumulated generator `T σ3/2` (eq 36), i.e. `T² = 25`;
    /// |+⟩ without control reaches it (⟨σ3⟩ = 0, so Var(σ3) = 1), and so must GRAPE.
    #[test]
    fn noiseless_emission_reaches_t_squared() {
        let cfg = SensorConfig::with_noise(Noise::Emission {
            gamma_plus: 0.0,
            gamma_minus: 0.0,
        });
        let all = AllPaulis::new(cfg).unwrap();
        let r = grape(&all, &few()).unwrap();
        assert!(
            (r.no_control_qfi - 25.0).abs() < 1e-9,
            "{}",
            r.no_control_qfi
        );
        assert!((r.qfi - 25.0).abs() < 1e-6, "{}", r.qfi);
        assert_eq!(r.controls[0].len(), 3);
    }

    /// The paper's emission: the three controls contain the preset's two (μ3 = 0), so the
    /// optimum with σ3 is at least the preset's.
    #[test]
    fn a_third_control_loses_nothing() {
        let cfg = SensorConfig::with_noise(Noise::emission());
        let two = grape(&cfg, &few()).unwrap();
        let three = grape(&AllPaulis::new(cfg).unwrap(), &few()).unwrap();
        assert!(
            three.qfi >= two.qfi * (1.0 - 1e-3),
            "{} {}",
            three.qfi,
            two.qfi
        );
        assert!(two.qfi > two.no_control_qfi);
    }
}
