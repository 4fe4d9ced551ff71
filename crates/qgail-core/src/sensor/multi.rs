//! The n-qubit sensor (n = 1..=4): the paper's one-qubit sensor (eq 34–35 or 35+37) on
//! every qubit, with tunable σz⊗σz couplings between neighbours.
//!
//! `H = (ω/2) Σ_i σ3⁽ⁱ⁾ + Σ_i Σ_c μ_ic σ_c⁽ⁱ⁾ + Σ_i ν_i σ3⁽ⁱ⁾σ3⁽ⁱ⁺¹⁾` (eq 26): the one-qubit
//! controls of the noise preset on every qubit (σ1 σ2 σ3 for dephasing, σ1 σ2 for emission),
//! then one coupling amplitude `ν_i` per neighbour pair `(i, i+1)` of an open chain
//! (n − 1 of them). Per-pair amplitudes contain the shared-amplitude family (all `ν_i`
//! equal), so the GRAPE optimum with them is at least as high. Every amplitude, couplings
//! included, obeys the same bound. The noise is the one-qubit preset's dissipator applied
//! to every qubit with the same rates (local, independent noise, eq 30). `∂ωH = Σ_i σ3⁽ⁱ⁾/2`.
//!
//! Qubit 0 is the leftmost tensor factor (the most significant bit of the basis index).
//! Every operator is the one-qubit preset's matrix embedded on its qubit, so for n = 1 the
//! model *is* [`SensorConfig::model`] and the probe [`SensorConfig::probe`], matrix for matrix:
//! the n = 1 sensor gives the one-qubit numbers to the last digit.

use num_complex::Complex64;

use super::dynamics::Dynamics;
use super::lindblad::{CMat, Jump, LindbladModel};
use super::mp::Params;
use super::presets::{pauli, SensorConfig};
use super::task::ControlTask;
use super::SensorError;

/// Largest number of qubits (the real superoperator is 4ⁿ × 4ⁿ: 256 × 256 at n = 4).
pub const MAX_QUBITS: usize = 4;

/// The probe state at t = 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Probe {
    /// The one-qubit probe on every qubit (`probe_bloch`, |+⟩ by default): `|+⟩^⊗n`.
    Product,
    /// `(|0…0⟩ + |1…1⟩)/√2` (ignores `probe_bloch`); |+⟩ for n = 1.
    Ghz,
}

impl Probe {
    /// Every probe, in order.
    pub const ALL: [Probe; 2] = [Probe::Product, Probe::Ghz];

    /// `product` or `ghz`.
    pub fn name(&self) -> &'static str {
        match self {
            Probe::Product => "product",
            Probe::Ghz => "ghz",
        }
    }
}

/// The settings of an n-qubit sensor; [`MultiQubitSensor::new`] checks them.
#[derive(Clone, Debug, PartialEq)]
pub struct MultiQubitConfig {
    /// The one-qubit task on every qubit: noise and rates, ω0, Δt, T, bound, ξ, C, and the
    /// product probe's Bloch vector.
    pub base: SensorConfig,
    /// Number of qubits, 1..=[`MAX_QUBITS`].
    pub qubits: usize,
    /// The estimated parameters: ω alone (eq 27–29) or ω and the noise rate η
    /// ([`super::mp`]; the environment's reward and GRAPE then use `Tr(W F⁻¹)`).
    pub params: Params,
    /// Probe state.
    pub probe: Probe,
}

impl Default for MultiQubitConfig {
    /// One qubit of the paper's dephasing task from |+⟩.
    fn default() -> Self {
        Self {
            base: SensorConfig::default(),
            qubits: 1,
            params: Params::Omega,
            probe: Probe::Product,
        }
    }
}

/// A checked n-qubit sensor: its model and probe are built once by [`Self::new`].
#[derive(Clone, Debug)]
pub struct MultiQubitSensor {
    cfg: MultiQubitConfig,
    model: LindbladModel,
    probe: CMat,
}

fn c(re: f64) -> Complex64 {
    Complex64::new(re, 0.0)
}

/// `I_{2^i} ⊗ op ⊗ I_{2^{n−1−i}}`: a one-qubit operator on qubit `i` of `n`. For n = 1 the
/// operator itself (no arithmetic).
pub fn embed(op: &CMat, i: usize, n: usize) -> CMat {
    if n == 1 {
        return op.clone();
    }
    let left = CMat::identity(1 << i, 1 << i);
    let right = CMat::identity(1 << (n - 1 - i), 1 << (n - 1 - i));
    left.kronecker(op).kronecker(&right)
}

/// `Σ_i embed(op, i)`, summed from qubit 0 (for n = 1 the operator itself).
fn sum_over_qubits(op: &CMat, n: usize) -> CMat {
    let mut sum = embed(op, 0, n);
    for i in 1..n {
        sum += embed(op, i, n);
    }
    sum
}

impl MultiQubitSensor {
    /// Check `cfg` (every field of the one-qubit task, and `qubits` in 1..=4) and build the
    /// model and probe. Errors name the field.
    pub fn new(cfg: MultiQubitConfig) -> Result<Self, SensorError> {
        if !(1..=MAX_QUBITS).contains(&cfg.qubits) {
            return Err(SensorError::InvalidConfig {
                field: "qubits".into(),
                reason: format!("must be between 1 and {MAX_QUBITS}, is {}", cfg.qubits),
            });
        }
        cfg.base.validate()?;
        let n = cfg.qubits;
        let steps = cfg.base.steps()?;
        // Per step, the trajectory keeps (∂x, x) (2·4ⁿ reals) for the adjoint gradient, and
        // `qfi_trajectory` the complex (ρ_k, ∂ωρ_k) (2·4ⁿ complex): 48·4ⁿ bytes. One qubit
        // keeps the paper sensor's own limit (checked by `validate`), so it accepts exactly
        // the tasks [`SensorConfig`] does.
        if n > 1 {
            crate::limits::check_alloc("steps = T/Δt", steps as f64, 48 << (2 * n)).map_err(
                |e| SensorError::InvalidConfig {
                    field: "time".into(),
                    reason: format!("{n} qubits: {e}"),
                },
            )?;
        }
        let one = cfg.base.model();
        let mut controls = Vec::with_capacity(n * one.controls.len() + n - 1);
        for i in 0..n {
            controls.extend(one.controls.iter().map(|h| embed(h, i, n)));
        }
        let [_, _, s3] = pauli();
        for i in 0..n.saturating_sub(1) {
            controls.push(embed(&s3, i, n) * embed(&s3, i + 1, n));
        }
        let jumps = (0..n)
            .flat_map(|i| {
                one.jumps.iter().map(move |j| Jump {
                    rate: j.rate,
                    op: embed(&j.op, i, n),
                })
            })
            .collect();
        let model = LindbladModel {
            h0: sum_over_qubits(&one.h0, n),
            dh0: sum_over_qubits(&one.dh0, n),
            controls,
            jumps,
        };
        let probe = match cfg.probe {
            Probe::Product => {
                let p = cfg.base.probe();
                (1..n).fold(p.clone(), |acc, _| acc.kronecker(&p))
            }
            Probe::Ghz => {
                let d = 1usize << n;
                let mut rho = CMat::zeros(d, d);
                for (i, j) in [(0, 0), (0, d - 1), (d - 1, 0), (d - 1, d - 1)] {
                    rho[(i, j)] = c(0.5);
                }
                rho
            }
        };
        model.validate()?;
        Ok(Self { cfg, model, probe })
    }

    /// The settings.
    pub fn config(&self) -> &MultiQubitConfig {
        &self.cfg
    }

    /// Number of qubits.
    pub fn qubits(&self) -> usize {
        self.cfg.qubits
    }

    /// The probe density matrix `ρ(0)`.
    pub fn probe(&self) -> &CMat {
        &self.probe
    }

    /// Names of the control columns: the one-qubit names for n = 1 (`mu_x, mu_y, mu_z`),
    /// else `q<i>_mu_x, …` per qubit, then `zz_q<i>_q<i+1>` per neighbour pair.
    pub fn control_names(&self) -> Vec<String> {
        let n = self.cfg.qubits;
        let one = self.cfg.base.noise.control_names();
        if n == 1 {
            return one.iter().map(|s| s.to_string()).collect();
        }
        let mut names: Vec<String> = (0..n)
            .flat_map(|i| one.iter().map(move |s| format!("q{i}_{s}")))
            .collect();
        names.extend((0..n - 1).map(|i| format!("zz_q{i}_q{}", i + 1)));
        names
    }
}

impl ControlTask for MultiQubitSensor {
    fn model(&self) -> LindbladModel {
        self.model.clone()
    }
    fn dynamics(&self) -> Result<Dynamics, SensorError> {
        Dynamics::new(&self.model, &self.probe, self.cfg.base.dt)
    }
    fn steps(&self) -> Result<usize, SensorError> {
        self.cfg.base.steps()
    }
    fn n_controls(&self) -> usize {
        self.model.controls.len()
    }
    fn bound(&self) -> Option<f64> {
        self.cfg.base.bound
    }
    /// Eq 36 with `∂ωH = Σ_i σ3⁽ⁱ⁾/2` (eigenvalue spread n): `(nT)²`, the Heisenberg limit.
    fn noiseless_limit(&self) -> f64 {
        let nt = self.cfg.qubits as f64 * self.cfg.base.time;
        nt * nt
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor::grape::{grape, GrapeOptions};
    use crate::sensor::{final_qfi, no_control_qfi, Noise};

    fn sensor(base: SensorConfig, qubits: usize, probe: Probe) -> MultiQubitSensor {
        MultiQubitSensor::new(MultiQubitConfig {
            base,
            qubits,
            probe,
            ..MultiQubitConfig::default()
        })
        .unwrap()
    }

    fn last(v: Vec<f64>) -> f64 {
        *v.last().unwrap()
    }

    #[test]
    fn refuses_bad_settings_naming_the_field() {
        for qubits in [0, 5] {
            let err = MultiQubitSensor::new(MultiQubitConfig {
                qubits,
                ..Default::default()
            })
            .unwrap_err()
            .to_string();
            assert_eq!(
                err,
                format!("invalid sensor config: `qubits` must be between 1 and 4, is {qubits}")
            );
        }
        let base = SensorConfig {
            dt: -0.1,
            ..SensorConfig::default()
        };
        let err = MultiQubitSensor::new(MultiQubitConfig {
            base,
            qubits: 2,
            probe: Probe::Ghz,
            ..MultiQubitConfig::default()
        })
        .unwrap_err();
        assert!(err.to_string().contains("`dt`"), "{err}");
    }

    #[test]
    fn one_qubit_is_the_paper_sensor_matrix_for_matrix() {
        for noise in [Noise::dephasing(), Noise::emission()] {
            let base = SensorConfig::with_noise(noise);
            let (one, s) = (base.model(), sensor(base.clone(), 1, Probe::Product));
            let m = s.model();
            assert_eq!(
                (&m.h0, &m.dh0, &m.controls),
                (&one.h0, &one.dh0, &one.controls)
            );
            assert_eq!(m.jumps.len(), one.jumps.len());
            for (a, b) in m.jumps.iter().zip(&one.jumps) {
                assert_eq!((a.rate, &a.op), (b.rate, &b.op));
            }
            assert_eq!(s.probe(), &base.probe());
            assert_eq!(sensor(base.clone(), 1, Probe::Ghz).probe(), &base.probe());
            assert_eq!(s.control_names(), base.noise.control_names());
            assert_eq!(s.noiseless_limit(), base.noiseless_limit());
            // GRAPE through the n-qubit sensor gives the one-qubit run bit for bit.
            let mut opts = GrapeOptions {
                restarts: 2,
                ..GrapeOptions::default()
            };
            opts.lbfgs.max_iter = 40;
            let (a, b) = (grape(&base, &opts).unwrap(), grape(&s, &opts).unwrap());
            assert_eq!(a.qfi.to_bits(), b.qfi.to_bits());
            assert_eq!(a.controls, b.controls);
            assert_eq!(a.no_control_qfi.to_bits(), b.no_control_qfi.to_bits());
        }
    }

    #[test]
    fn names_and_shapes() {
        let s = sensor(SensorConfig::default(), 3, Probe::Product);
        assert_eq!(s.n_controls(), 3 * 3 + 2);
        let names = s.control_names();
        assert_eq!(names[..4], ["q0_mu_x", "q0_mu_y", "q0_mu_z", "q1_mu_x"]);
        assert_eq!(names[9..], ["zz_q0_q1", "zz_q1_q2"]);
        let e = sensor(SensorConfig::with_noise(Noise::emission()), 4, Probe::Ghz);
        assert_eq!((e.n_controls(), e.model().jumps.len()), (4 * 2 + 3, 8));
        assert_eq!(e.probe().nrows(), 16);
        assert!((e.probe().trace().re - 1.0).abs() < 1e-15);
        assert_eq!(e.noiseless_limit(), 400.0);
        // σz⊗σz on qubits (1, 2) of 3: diagonal, +1 where bits 1 and 2 agree.
        let zz = &s.model().controls[10];
        for i in 0..8 {
            let want = if (i >> 1 & 1) == (i & 1) { 1.0 } else { -1.0 };
            assert_eq!(zz[(i, i)].re, want);
        }
    }

    #[test]
    fn independent_qubits_add_their_qfi() {
        // Product probe, zero couplings: each qubit evolves on its own and F is additive.
        for noise in [Noise::dephasing(), Noise::emission()] {
            let base = SensorConfig {
                time: 2.0,
                ..SensorConfig::with_noise(noise)
            };
            let p = base.n_controls();
            let one_q = |k: usize, q: usize| -> Vec<f64> {
                (0..p)
                    .map(|j| ((k * 7 + j * 3 + q * 5) as f64 * 0.37).sin() * 1.5)
                    .collect()
            };
            let steps = base.steps().unwrap();
            let f1 = |q: usize| {
                let c: Vec<Vec<f64>> = (0..steps).map(|k| one_q(k, q)).collect();
                final_qfi(&base, &c).unwrap()
            };
            for n in 2..=3 {
                let s = sensor(base.clone(), n, Probe::Product);
                let c: Vec<Vec<f64>> = (0..steps)
                    .map(|k| {
                        let mut row: Vec<f64> = (0..n).flat_map(|q| one_q(k, q)).collect();
                        row.extend(vec![0.0; n - 1]);
                        row
                    })
                    .collect();
                let want: f64 = (0..n).map(f1).sum();
                let f = final_qfi(&s, &c).unwrap();
                assert!((f - want).abs() < 1e-10 * want, "n = {n}: {f} vs {want}");
            }
        }
    }

    #[test]
    fn ghz_reaches_heisenberg_without_noise_and_decays_n_times_faster() {
        // Dephasing along σ3 (ϑ = 0) at rate η: one qubit's coherence decays as e^{−ηt};
        // the GHZ coherence |0…0⟩⟨1…1| as e^{−nηt}, with phase n ω t: F = (nT)² e^{−2nηT}.
        // The product probe gives n T² e^{−2ηT}. η = 0 gives (nT)² and nT².
        for eta in [0.0, 0.1] {
            let base = SensorConfig {
                noise: Noise::Dephasing {
                    eta,
                    theta: 0.0,
                    phi: 0.0,
                },
                time: 3.0,
                ..SensorConfig::default()
            };
            for n in 2..=3 {
                let nf = n as f64;
                let ghz = last(no_control_qfi(&sensor(base.clone(), n, Probe::Ghz)).unwrap());
                let want = (nf * 3.0).powi(2) * (-2.0 * nf * eta * 3.0).exp();
                assert!(
                    (ghz - want).abs() < 1e-10 * want,
                    "GHZ n = {n}: {ghz} vs {want}"
                );
                let prod = last(no_control_qfi(&sensor(base.clone(), n, Probe::Product)).unwrap());
                let want = nf * 9.0 * (-2.0 * eta * 3.0).exp();
                assert!(
                    (prod - want).abs() < 1e-10 * want,
                    "product n = {n}: {prod}"
                );
            }
        }
    }
}
