//! Physics of the sensor: reference values, analytic limits, state validity, exact ∂ωρ,
//! and the adjoint QFI gradient against finite differences.

use num_complex::Complex64;
use qgail_core::sensor::lindblad::{CMat, Jump, LindbladModel};
use qgail_core::sensor::{
    final_qfi, flatten, grape, no_control_qfi, GrapeOptions, Noise, SensorConfig,
};
use rand::{Rng, SeedableRng};

fn dephasing() -> SensorConfig {
    SensorConfig::default()
}

fn emission() -> SensorConfig {
    SensorConfig::with_noise(Noise::emission())
}

fn random_controls(cfg: &SensorConfig, seed: u64, scale: f64) -> Vec<Vec<f64>> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..cfg.steps().unwrap())
        .map(|_| {
            (0..cfg.n_controls())
                .map(|_| rng.random_range(-scale..=scale))
                .collect()
        })
        .collect()
}

#[test]
fn no_control_reference_values() {
    // Reference from an independent implementation with exact derivatives: 12.1238.
    let f = *no_control_qfi(&dephasing()).unwrap().last().unwrap();
    assert!((f - 12.1238).abs() < 5e-5, "{f}");
    // Emission without control: T² e^{−γT} at every step (coherence decays at γ/2).
    for time in [5.0, 10.0] {
        let cfg = SensorConfig { time, ..emission() };
        for (k, f) in no_control_qfi(&cfg).unwrap().iter().enumerate() {
            let t = (k + 1) as f64 * cfg.dt;
            assert!(
                (f - t * t * (-0.1 * t).exp()).abs() < 1e-10 * t * t,
                "t = {t}: {f}"
            );
        }
    }
    let f = *no_control_qfi(&emission()).unwrap().last().unwrap();
    assert!((f - 15.1633).abs() < 5e-5);
}

#[test]
fn dephasing_along_sigma3_is_analytic() {
    // n = z (ϑ = 0): (η/2)(σ3ρσ3 − ρ) damps the coherence as e^{−ηt}, so |∂ωr| = t e^{−ηt}
    // and F(T) = T² e^{−2ηT} (equal to T² e^{−η'T} with η' = 2η, the coherence-decay rate
    // of the |0⟩⟨1| element squared). Controls along σ3 commute and do not change it.
    for time in [5.0, 10.0] {
        let cfg = SensorConfig {
            noise: Noise::Dephasing {
                eta: 0.1,
                theta: 0.0,
                phi: 0.0,
            },
            time,
            ..SensorConfig::default()
        };
        let want = time * time * (-2.0 * 0.1 * time).exp();
        let f = *no_control_qfi(&cfg).unwrap().last().unwrap();
        assert!((f - want).abs() < 1e-10 * want, "{f} vs {want}");
        let z_only: Vec<Vec<f64>> = (0..cfg.steps().unwrap())
            .map(|k| vec![0.0, 0.0, (k as f64 * 0.37).sin()])
            .collect();
        let f = final_qfi(&cfg, &z_only).unwrap();
        assert!((f - want).abs() < 1e-10 * want);
    }
}

#[test]
fn states_stay_physical_along_random_trajectories() {
    for cfg in [
        dephasing(),
        emission(),
        SensorConfig {
            time: 10.0,
            bound: None,
            ..dephasing()
        },
    ] {
        let dynamics = cfg.dynamics().unwrap();
        let controls = random_controls(&cfg, 3, 4.0);
        let traj = dynamics
            .trajectory(&flatten(&controls, cfg.n_controls()).unwrap())
            .unwrap();
        assert_eq!(traj.len(), cfg.steps().unwrap() + 1);
        for (rho, drho) in &traj {
            assert!((rho.trace() - Complex64::new(1.0, 0.0)).norm() < 1e-12);
            assert!(drho.trace().norm() < 1e-12, "∂ρ must be traceless");
            assert!((rho - rho.adjoint()).iter().all(|z| z.norm() < 1e-14));
            assert!((drho - drho.adjoint()).iter().all(|z| z.norm() < 1e-14));
            let eig = nalgebra::SymmetricEigen::new(rho.clone()).eigenvalues;
            assert!(
                eig.iter().all(|&l| l > -1e-12 && l < 1.0 + 1e-12),
                "{eig:?}"
            );
        }
    }
}

#[test]
fn derivative_is_exact_against_finite_differences_in_omega() {
    let cfg = dephasing();
    let controls = flatten(&random_controls(&cfg, 5, 2.0), 3).unwrap();
    let steps = cfg.steps().unwrap();
    let at = |omega0: f64| {
        let c = SensorConfig {
            omega0,
            ..cfg.clone()
        };
        c.dynamics().unwrap().final_state(&controls, steps).unwrap()
    };
    let exact = at(1.0);
    let h = 1e-4;
    let fd = (at(1.0 + h).rho - at(1.0 - h).rho) / Complex64::new(2.0 * h, 0.0);
    let err = (&exact.drho - &fd)
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max);
    let scale = exact.drho.iter().map(|z| z.norm()).fold(0.0, f64::max);
    // Central differences are accurate to O(h²) ≈ 1e-8 here.
    assert!(
        err < 1e-7 * scale,
        "max |∂ρ − FD| = {err:e} (scale {scale})"
    );
}

#[test]
fn qfi_gradient_matches_finite_differences() {
    for (cfg, seed) in [(dephasing(), 11), (emission(), 12)] {
        let dynamics = cfg.dynamics().unwrap();
        let steps = cfg.steps().unwrap();
        let controls = flatten(&random_controls(&cfg, seed, 1.5), cfg.n_controls()).unwrap();
        let (f, grad) = dynamics.qfi_and_gradient(&controls).unwrap();
        let f_direct = dynamics.final_state(&controls, steps).unwrap().sld.qfi;
        assert!((f - f_direct).abs() < 1e-12 * f);
        let h = 1e-5;
        let gmax = grad.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        for i in (0..controls.len()).step_by(7).chain([controls.len() - 1]) {
            let mut up = controls.clone();
            let mut dn = controls.clone();
            up[i] += h;
            dn[i] -= h;
            let fd = (dynamics.final_state(&up, steps).unwrap().sld.qfi
                - dynamics.final_state(&dn, steps).unwrap().sld.qfi)
                / (2.0 * h);
            assert!(
                (fd - grad[i]).abs() < 1e-6 * gmax.max(1.0),
                "component {i}: adjoint {} vs FD {fd}",
                grad[i]
            );
        }
    }
}

#[test]
fn general_dimension_qutrit() {
    // A qutrit with H0 = ω diag(1, 0, −1), probe (|0⟩ + |2⟩)/√2, no noise:
    // F = 4 Var(∂ωH) T² = 4 T². With a weak jump the trace and Hermiticity are kept.
    let c = |x: f64| Complex64::new(x, 0.0);
    let diag = CMat::from_diagonal(&nalgebra::DVector::from_vec(vec![c(1.0), c(0.0), c(-1.0)]));
    let mut lower = CMat::zeros(3, 3);
    lower[(1, 0)] = c(1.0);
    let mut x01 = CMat::zeros(3, 3);
    x01[(0, 1)] = c(1.0);
    x01[(1, 0)] = c(1.0);
    let mut probe = CMat::zeros(3, 3);
    for (i, j) in [(0, 0), (0, 2), (2, 0), (2, 2)] {
        probe[(i, j)] = c(0.5);
    }
    let model = |rate: f64| LindbladModel {
        h0: diag.clone(),
        dh0: diag.clone(),
        controls: vec![x01.clone()],
        jumps: vec![Jump {
            rate,
            op: lower.clone(),
        }],
    };
    let dynamics = qgail_core::sensor::Dynamics::new(&model(0.0), &probe, 0.1).unwrap();
    let fs = dynamics.final_state(&[0.0; 30], 30).unwrap();
    assert!((fs.sld.qfi - 4.0 * 9.0).abs() < 1e-9, "{}", fs.sld.qfi);
    let noisy = qgail_core::sensor::Dynamics::new(&model(0.2), &probe, 0.1).unwrap();
    let controls: Vec<f64> = (0..30).map(|k| (k as f64 * 0.3).cos()).collect();
    for (rho, _) in noisy.trajectory(&controls).unwrap() {
        assert!((rho.trace() - c(1.0)).norm() < 1e-12);
        assert!((&rho - rho.adjoint()).iter().all(|z| z.norm() < 1e-14));
    }
    let (_, grad) = noisy.qfi_and_gradient(&controls).unwrap();
    let h = 1e-5;
    let mut up = controls.clone();
    up[4] += h;
    let mut dn = controls.clone();
    dn[4] -= h;
    let fd = (noisy.final_state(&up, 30).unwrap().sld.qfi
        - noisy.final_state(&dn, 30).unwrap().sld.qfi)
        / (2.0 * h);
    assert!((fd - grad[4]).abs() < 1e-6 * grad[4].abs().max(1.0));
    let bad = LindbladModel {
        controls: vec![lower.clone()],
        ..model(0.1)
    };
    assert!(qgail_core::sensor::Dynamics::new(&bad, &probe, 0.1)
        .unwrap_err()
        .to_string()
        .contains("Hermitian"));
}

#[test]
fn short_grape_reaches_the_references() {
    // One restart of the default start, few iterations (debug build friendly).
    let mut opts = GrapeOptions {
        restarts: 1,
        ..GrapeOptions::default()
    };
    opts.lbfgs.max_iter = 150;
    let r = grape(&dephasing(), &opts).unwrap();
    assert!(r.qfi >= 15.21, "dephasing GRAPE {}", r.qfi);
    assert!(r.controls.iter().flatten().all(|u| u.abs() <= 4.0));
    assert!((final_qfi(&dephasing(), &r.controls).unwrap() - r.qfi).abs() < 1e-12);
    opts.lbfgs.max_iter = 100;
    let r = grape(&emission(), &opts).unwrap();
    assert!(r.qfi >= 16.17, "emission GRAPE {}", r.qfi);
    assert!((r.no_control_qfi - 15.1633).abs() < 5e-5);
    assert_eq!(r.noiseless_limit, 25.0);
    // A tight bound binds and is respected.
    let tight = SensorConfig {
        bound: Some(0.3),
        ..dephasing()
    };
    opts.lbfgs.max_iter = 30;
    let r = grape(&tight, &opts).unwrap();
    assert!(r.controls.iter().flatten().all(|u| u.abs() <= 0.3 + 1e-15));
}
