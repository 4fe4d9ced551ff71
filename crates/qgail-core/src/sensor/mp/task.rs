//! [`MpSensor`]: the n-qubit sensor with the exact derivative of the state with respect to
//! every estimated parameter, and the adjoint gradient of `Tr(W F⁻¹)`.
//!
//! The generator depends on η only through the dissipators, which are linear in their rates:
//! `∂ηL = Σ_j (∂rate_j/∂η) D[A_j]`, i.e. the dissipator of the same model with η = 1 and every
//! other rate 0 (rate 1/2 on `σn` per qubit for eq 34, rate 1 on `σ+` per qubit for eq 37). So
//! `(∂ηx, x)` obeys the same block system as `(∂ωx, x)` with `∂ηL` in place of `∂ωL`, and
//! [`Dynamics::with_derivative`] propagates it exactly (ρ is the same in both).
//!
//! Gradient: `J` depends on the final vectors `v_i = (∂_ix, x)` of each parameter's dynamics.
//! The cotangent of `v_ω` is `(∂J/∂(∂ωx), ∂J/∂x)`, that of `v_η` is `(∂J/∂(∂ηx), 0)` (x is
//! counted once), and `∂J/∂μ = Σ_i vjp_i(g_i)`: one adjoint sweep per parameter. In
//! coordinates `∂J/∂x_a = Re tr(B_a G)` for the Hermitian derivatives `G` of [`super::fisher`].

use nalgebra::DMatrix;

use super::super::dynamics::Dynamics;
use super::super::lindblad::{add_dissipator, trace_prod, CMat, HermitianBasis};
use super::super::multi::{MultiQubitConfig, MultiQubitSensor};
use super::super::presets::Noise;
use super::super::task::ControlTask;
use super::super::SensorError;
use super::fisher::{bound_and_cotangents, qfi_matrix, weighted_bound, FisherMatrix};
use super::params::{Param, Params};

/// The sensor with one exact derivative per estimated parameter.
#[derive(Clone, Debug)]
pub struct MpSensor {
    sensor: MultiQubitSensor,
    weights: Vec<f64>,
    /// One per parameter of [`MultiQubitConfig::params`], in order (ω first).
    dynamics: Vec<Dynamics>,
}

/// The final state of a control sequence with its QFI matrix.
#[derive(Clone, Debug)]
pub struct MpState {
    pub rho: CMat,
    /// `∂_iρ` per parameter.
    pub drhos: Vec<CMat>,
    pub fisher: FisherMatrix,
}

/// The noise of `noise`'s kind with η = 1 and every other rate 0 (axes kept).
fn unit_rate(noise: &Noise) -> Noise {
    match *noise {
        Noise::Dephasing { theta, phi, .. } => Noise::Dephasing {
            eta: 1.0,
            theta,
            phi,
        },
        Noise::Emission { .. } => Noise::Emission {
            gamma_plus: 1.0,
            gamma_minus: 0.0,
        },
    }
}

/// The real superoperator `∂ηL` of `cfg`'s model (see the top of this file).
pub fn eta_generator(cfg: &MultiQubitConfig) -> Result<DMatrix<f64>, SensorError> {
    let mut unit = cfg.clone();
    unit.base.noise = unit_rate(&cfg.base.noise);
    let model = MultiQubitSensor::new(unit)?.model();
    let basis = HermitianBasis::new(model.dim());
    let mut dl = DMatrix::zeros(basis.len(), basis.len());
    add_dissipator(&mut dl, &model.jumps, &basis);
    Ok(dl)
}

impl MpSensor {
    /// The sensor of `sensor`'s config (its `params`) with weights `W = diag(weights)`.
    pub fn new(sensor: MultiQubitSensor, weights: Vec<f64>) -> Result<Self, SensorError> {
        let params = sensor.config().params;
        params.check_weights(&weights)?;
        let mut dynamics = Vec::with_capacity(params.len());
        for p in params.list() {
            dynamics.push(match p {
                Param::Omega => sensor.dynamics()?,
                Param::Eta => Dynamics::with_derivative(
                    &sensor.model(),
                    sensor.probe(),
                    sensor.config().base.dt,
                    &eta_generator(sensor.config())?,
                )?,
            });
        }
        Ok(Self {
            sensor,
            weights,
            dynamics,
        })
    }

    /// With the default weights `W = I`.
    pub fn with_default_weights(sensor: MultiQubitSensor) -> Result<Self, SensorError> {
        let w = sensor.config().params.default_weights();
        Self::new(sensor, w)
    }

    /// The underlying sensor task.
    pub fn sensor(&self) -> &MultiQubitSensor {
        &self.sensor
    }

    /// The estimated parameters.
    pub fn params(&self) -> Params {
        self.sensor.config().params
    }

    /// The diagonal of `W`.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// One [`Dynamics`] per parameter (ω's is the sensor's own).
    pub fn dynamics(&self) -> &[Dynamics] {
        &self.dynamics
    }

    /// Initial combined state: every parameter's `(∂x, x)`, concatenated.
    pub fn initial_real(&self) -> Vec<f64> {
        self.dynamics
            .iter()
            .flat_map(|d| d.initial_real())
            .collect()
    }

    /// One exact step of the combined state with amplitudes `mu`.
    pub fn step_real(&self, v: &[f64], mu: &[f64]) -> Vec<f64> {
        let len = v.len() / self.dynamics.len();
        self.dynamics
            .iter()
            .zip(v.chunks_exact(len))
            .flat_map(|(d, vi)| d.step_real(vi, mu))
            .collect()
    }

    /// `ρ`, the `∂_iρ` and the QFI matrix of a combined state.
    pub fn state_of(&self, v: &[f64]) -> MpState {
        let len = v.len() / self.dynamics.len();
        let mut rho = None;
        let mut drhos = Vec::with_capacity(self.dynamics.len());
        for (d, vi) in self.dynamics.iter().zip(v.chunks_exact(len)) {
            let (r, dr) = d.unpack(vi);
            rho.get_or_insert(r);
            drhos.push(dr);
        }
        let rho = rho.expect("at least one parameter");
        let fisher = qfi_matrix(&rho, &drhos);
        MpState { rho, drhos, fisher }
    }

    /// `Tr(W F⁻¹)` of a combined state (error if F is singular).
    pub fn bound_of(&self, v: &[f64]) -> Result<f64, SensorError> {
        weighted_bound(&self.state_of(v).fisher.f, &self.weights, "QFI matrix")
    }

    /// Final state and QFI matrix of `controls` (row-major, `T/Δt` rows, used as given).
    pub fn final_state(&self, controls: &[f64]) -> Result<MpState, SensorError> {
        let steps = self.sensor.steps()?;
        let mut v = Vec::new();
        for d in &self.dynamics {
            v.extend(d.final_real(controls, steps)?);
        }
        Ok(self.state_of(&v))
    }

    /// `Tr(W F⁻¹)` at T and its exact gradient with respect to every amplitude (row-major).
    pub fn bound_and_gradient(&self, controls: &[f64]) -> Result<(f64, Vec<f64>), SensorError> {
        let steps = self.sensor.steps()?;
        let finals: Vec<Vec<f64>> = self
            .dynamics
            .iter()
            .map(|d| d.final_real(controls, steps))
            .collect::<Result<_, _>>()?;
        let s = self.state_of(&finals.concat());
        let (bound, g_rho, g_d) = bound_and_cotangents(&s.fisher, &self.weights)?;
        let basis = self.dynamics[0].basis();
        let n = basis.len();
        let coords =
            |g: &CMat| -> Vec<f64> { basis.mats().iter().map(|b| trace_prod(b, g).re).collect() };
        let g_x = coords(&g_rho);
        let mut grad = vec![0.0; controls.len()];
        for (i, d) in self.dynamics.iter().enumerate() {
            let mut g = coords(&g_d[i]);
            g.extend(if i == 0 { g_x.clone() } else { vec![0.0; n] });
            for (a, b) in grad.iter_mut().zip(d.vjp(controls, &g)?) {
                *a += b;
            }
        }
        Ok((bound, grad))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor::{final_qfi, SensorConfig};

    fn mp(noise: Noise, qubits: usize) -> MpSensor {
        let cfg = MultiQubitConfig {
            base: SensorConfig::with_noise(noise),
            qubits,
            params: Params::OmegaEta,
            ..MultiQubitConfig::default()
        };
        MpSensor::with_default_weights(MultiQubitSensor::new(cfg).unwrap()).unwrap()
    }

    fn wiggle(steps: usize, p: usize) -> Vec<f64> {
        (0..steps * p)
            .map(|i| 0.8 * ((i as f64) * 0.37).sin() - 0.3)
            .collect()
    }

    /// The sensors the tests below run on (dephasing and emission on one qubit, dephasing on
    /// two), each with its steps, its number of controls and a fixed control sequence.
    fn cases() -> Vec<(Noise, usize, MpSensor, usize, usize, Vec<f64>)> {
        [
            (Noise::dephasing(), 1),
            (Noise::emission(), 1),
            (Noise::dephasing(), 2),
        ]
        .into_iter()
        .map(|(noise, qubits)| {
            let s = mp(noise.clone(), qubits);
            let steps = s.sensor().steps().unwrap();
            let p = s.sensor().n_controls();
            (noise, qubits, s, steps, p, wiggle(steps, p))
        })
        .collect()
    }

    /// ∂ηρ against central differences of ρ(T) in η, and F_ωω against today's QFI.
    #[test]
    fn eta_derivative_is_exact_and_omega_entry_is_the_qfi() {
        for (noise, qubits, s, steps, p, mu) in cases() {
            let st = s.final_state(&mu).unwrap();
            let rho_at = |eta: f64| {
                let mut cfg = s.sensor().config().clone();
                cfg.base.noise = match noise {
                    Noise::Dephasing { theta, phi, .. } => Noise::Dephasing { eta, theta, phi },
                    Noise::Emission { gamma_minus, .. } => Noise::Emission {
                        gamma_plus: eta,
                        gamma_minus,
                    },
                };
                let d = MultiQubitSensor::new(cfg).unwrap().dynamics().unwrap();
                d.final_state(&mu, steps).unwrap().rho
            };
            let h = 1e-5;
            let fd = (rho_at(0.1 + h) - rho_at(0.1 - h)) / num_complex::Complex64::from(2.0 * h);
            let err = (&fd - &st.drhos[1])
                .iter()
                .map(|z| z.norm())
                .fold(0.0, f64::max);
            // Central differences: truncation ~h²·∂³ρ/∂η³ ≈ 1e-10·T³.
            assert!(err < 1e-7, "{noise:?} n={qubits}: {err}");
            let rows: Vec<Vec<f64>> = mu.chunks(p).map(|r| r.to_vec()).collect();
            let f = final_qfi(s.sensor(), &rows).unwrap();
            assert!((st.fisher.f[(0, 0)] - f).abs() < 1e-12 * f);
        }
    }

    /// The adjoint gradient of Tr(W F⁻¹) against central differences.
    #[test]
    fn bound_gradient_matches_finite_differences() {
        for (noise, qubits, s, steps, p, mu) in cases() {
            let (j, g) = s.bound_and_gradient(&mu).unwrap();
            let st = s.final_state(&mu).unwrap();
            let direct = weighted_bound(&st.fisher.f, s.weights(), "QFI matrix").unwrap();
            assert!((j - direct).abs() < 1e-14 * j);
            let h = 1e-6;
            for idx in [0, 7, steps * p / 2, steps * p - 1] {
                let mut up = mu.clone();
                up[idx] += h;
                let mut dn = mu.clone();
                dn[idx] -= h;
                let fd = (s.bound_and_gradient(&up).unwrap().0
                    - s.bound_and_gradient(&dn).unwrap().0)
                    / (2.0 * h);
                assert!(
                    (fd - g[idx]).abs() < 1e-6 * g[idx].abs().max(1e-3),
                    "{noise:?} n={qubits} [{idx}]: {fd} vs {}",
                    g[idx]
                );
            }
        }
    }
}
