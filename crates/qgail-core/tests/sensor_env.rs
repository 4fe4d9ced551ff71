//! The sensor environment: eq 32 observations, clipping, errors, and the reward sequence
//! against eq 33 computed by an independent implementation (complex column-stacked
//! Liouvillian, nalgebra's matrix exponential, ∂ωρ by central differences in ω, and the
//! Bloch-vector QFI formula).

use nalgebra::DMatrix;
use num_complex::Complex64;
use qgail_core::envs::{Action, Env, EnvError, Space};
use qgail_core::sensor::{make_env, qfi_trajectory, Noise, SensorConfig, SensorEnv};

type C = Complex64;

fn pauli() -> [DMatrix<C>; 3] {
    let (o, l, i) = (C::new(0.0, 0.0), C::new(1.0, 0.0), C::new(0.0, 1.0));
    [
        DMatrix::from_row_slice(2, 2, &[o, l, l, o]),
        DMatrix::from_row_slice(2, 2, &[o, -i, i, o]),
        DMatrix::from_row_slice(2, 2, &[l, o, o, -l]),
    ]
}

/// Column-stacking superoperator of X ↦ A X B: Bᵀ ⊗ A.
fn sandwich(a: &DMatrix<C>, b: &DMatrix<C>) -> DMatrix<C> {
    b.transpose().kronecker(a)
}

/// Independent ρ(t_k) for k = 1..=N under the paper's dephasing with controls.
fn reference_states(omega: f64, controls: &[Vec<f64>], dt: f64) -> Vec<DMatrix<C>> {
    let [s1, s2, s3] = pauli();
    let id = DMatrix::<C>::identity(2, 2);
    let th = std::f64::consts::FRAC_PI_4;
    let sn = &s1 * C::from(th.sin()) + &s3 * C::from(th.cos());
    let eta = 0.1;
    let diss = (sandwich(&sn, &sn) - sandwich(&id, &id)) * C::from(eta / 2.0);
    let mut vec_rho = DMatrix::<C>::from_element(4, 1, C::from(0.5));
    let mut out = Vec::new();
    for mu in controls {
        let h = &s3 * C::from(omega / 2.0)
            + &s1 * C::from(mu[0])
            + &s2 * C::from(mu[1])
            + &s3 * C::from(mu[2]);
        let l = (sandwich(&h, &id) - sandwich(&id, &h)) * C::new(0.0, -1.0) + &diss;
        vec_rho = (l * C::from(dt)).exp() * vec_rho;
        out.push(DMatrix::from_column_slice(2, 2, vec_rho.as_slice()));
    }
    out
}

fn bloch(m: &DMatrix<C>) -> [f64; 3] {
    [
        2.0 * m[(1, 0)].re,
        2.0 * m[(1, 0)].im,
        (m[(0, 0)] - m[(1, 1)]).re,
    ]
}

fn bloch_qfi(rho: &DMatrix<C>, drho: &DMatrix<C>) -> f64 {
    let (r, d) = (bloch(rho), bloch(drho));
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    dot(d, d) + dot(r, d).powi(2) / (1.0 - dot(r, r))
}

fn reference_qfi(controls: &[Vec<f64>]) -> Vec<f64> {
    let h = 1e-5;
    let (up, dn, mid) = (
        reference_states(1.0 + h, controls, 0.1),
        reference_states(1.0 - h, controls, 0.1),
        reference_states(1.0, controls, 0.1),
    );
    (0..controls.len())
        .map(|k| bloch_qfi(&mid[k], &((&up[k] - &dn[k]) / C::from(2.0 * h))))
        .collect()
}

#[test]
fn reward_sequence_matches_eq_33() {
    let mut env = make_env("sensor-dephasing").unwrap();
    let n = env.steps();
    assert_eq!(n, 50);
    let controls: Vec<Vec<f64>> = (0..n)
        .map(|k| vec![(k as f64 * 0.4).sin(), 0.5 * (k as f64 * 0.1).cos(), -0.3])
        .collect();
    let f = reference_qfi(&controls);
    let f_nc = reference_qfi(&vec![vec![0.0; 3]; n]);
    env.reset(Some(0)).unwrap();
    let (xi, c) = (1.001, 10.0);
    for k in 0..n {
        let step = env.step(&Action::Continuous(controls[k].clone())).unwrap();
        let mut want = 10.0 * (f[k] - xi * f_nc[k]) / f_nc[k];
        if k == n - 1 {
            want *= c;
        }
        assert!(
            (step.reward - want).abs() < 1e-6 * want.abs().max(1.0),
            "step {k}: {} vs {want}",
            step.reward
        );
        assert!((step.info.qfi.unwrap() - f[k]).abs() < 1e-6 * f[k].max(1.0));
        assert_eq!(step.truncated, k == n - 1);
        assert!(!step.terminated);
    }
    assert!(matches!(
        env.step(&Action::Continuous(vec![0.0; 3])),
        Err(EnvError::EpisodeFinished { .. })
    ));
    // info.qfi agrees with the library's trajectory evaluation.
    let lib = qfi_trajectory(env.config(), &controls).unwrap();
    env.reset(None).unwrap();
    for (k, want) in lib.iter().enumerate() {
        let s = env.step(&Action::Continuous(controls[k].clone())).unwrap();
        assert_eq!(s.info.qfi.unwrap(), *want);
    }
}

#[test]
fn observation_is_eq_32_and_actions_are_clipped() {
    let mut env = make_env("sensor-emission").unwrap();
    assert_eq!(env.id(), "sensor-emission");
    assert_eq!(env.observation_space().dim(), 8);
    assert_eq!(
        env.action_space(),
        Space::Box {
            low: vec![-4.0; 2],
            high: vec![4.0; 2]
        }
    );
    assert!(matches!(
        env.step(&Action::Continuous(vec![0.0; 2])),
        Err(EnvError::NotReset { .. })
    ));
    let obs = env.reset(None).unwrap();
    let want = [0.5, 0.5, 0.5, 0.5, 0.0, 0.0, 0.0, 0.0];
    assert!(
        obs.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-15),
        "{obs:?}"
    );
    let a = env.step(&Action::Continuous(vec![10.0, -0.2])).unwrap();
    let mut env2 = make_env("sensor-emission").unwrap();
    env2.reset(None).unwrap();
    let b = env2.step(&Action::Continuous(vec![4.0, -0.2])).unwrap();
    assert_eq!(a, b);
    // Observation: Re then Im of ρ00, ρ01, ρ10, ρ11; Hermitian, trace 1.
    let o = &a.observation;
    assert!(
        (o[0] + o[3] - 1.0).abs() < 1e-12
            && (o[1] - o[2]).abs() < 1e-12
            && (o[5] + o[6]).abs() < 1e-12
    );
    assert!(o[4].abs() < 1e-12 && o[7].abs() < 1e-12);
    for bad in [
        Action::Continuous(vec![f64::NAN, 0.0]),
        Action::Continuous(vec![0.0]),
        Action::Discrete(1),
    ] {
        let e = env.step(&bad).unwrap_err();
        assert!(matches!(e, EnvError::InvalidAction { .. }), "{e}");
    }
    assert!(matches!(
        make_env("sensor-foo"),
        Err(EnvError::UnknownEnv(..))
    ));
}

#[test]
fn configurable_horizon_bound_and_reward() {
    let cfg = SensorConfig {
        time: 10.0,
        bound: None,
        xi: 1.0,
        final_factor: 1.0,
        ..SensorConfig::with_noise(Noise::emission())
    };
    let mut env = SensorEnv::new(cfg).unwrap();
    assert_eq!(env.steps(), 100);
    env.reset(None).unwrap();
    let mut total = 0.0;
    for _ in 0..100 {
        // No control and ξ = 1: every reward is exactly 0 (F = F_nc).
        let s = env.step(&Action::Continuous(vec![0.0, 0.0])).unwrap();
        total += s.reward.abs();
    }
    assert!(total < 1e-12);
    assert_eq!(env.action_space().dim(), 2);
    let bad = SensorConfig {
        time: 5.05,
        ..SensorConfig::default()
    };
    let e = SensorEnv::new(bad).unwrap_err().to_string();
    assert!(e.contains("time") && e.contains("whole number"), "{e}");
}

#[test]
fn grape_controls_replayed_in_the_env_give_the_grape_qfi() {
    use qgail_core::sensor::{grape, GrapeOptions};
    let cfg = SensorConfig::with_noise(Noise::emission());
    let mut opts = GrapeOptions {
        restarts: 1,
        ..GrapeOptions::default()
    };
    opts.lbfgs.max_iter = 30;
    let r = grape(&cfg, &opts).unwrap();
    let mut env = SensorEnv::new(cfg).unwrap();
    env.reset(None).unwrap();
    let mut last = 0.0;
    for row in &r.controls {
        last = env
            .step(&Action::Continuous(row.clone()))
            .unwrap()
            .info
            .qfi
            .unwrap();
    }
    assert!((last - r.qfi).abs() < 1e-12 * r.qfi, "{last} vs {}", r.qfi);
}

/// Appendix D's T = 10 runs: the task id carries the evolution time and step. The
/// uncontrolled QFI at T = 10 is the one `qgail sensor grape --time 10` prints beside GRAPE's
/// (dephasing 21.981, emission 36.788; `no_control_qfi` of the same config).
#[test]
fn task_ids_carry_the_evolution_time_and_step() {
    for (id, steps, f_nc) in [
        ("sensor-dephasing-T10", 100, 21.981),
        ("sensor-emission-T10", 100, 36.788),
        ("sensor-dephasing-T10-dt0.05", 200, f64::NAN),
        ("sensor-emission", 50, f64::NAN),
    ] {
        let env = make_env(id).unwrap();
        assert_eq!((env.id(), env.steps()), (id, steps), "{id}");
        let last = *env.no_control_qfi().last().unwrap();
        assert!(f_nc.is_nan() || (last - f_nc).abs() < 5e-4, "{id}: {last}");
        assert!(qgail_core::tasks::is_sensor(id), "{id}");
        assert_eq!(qgail_core::tasks::make(id).unwrap().id(), id);
    }
    for (id, says) in [
        (
            "sensor-dephasing-T10.0",
            "write this task as `sensor-dephasing-T10`",
        ),
        (
            "sensor-dephasing-T5",
            "write this task as `sensor-dephasing`",
        ),
        ("sensor-dephasing-T-1", "`T`: expected a positive number"),
        ("sensor-dephasing-X3", "`-ghz`, `-mp`, `-T<time>` and"),
        ("sensor-dephasing-Tabc", "expected a positive number"),
    ] {
        let e = make_env(id).err().unwrap().to_string();
        assert!(e.contains(says), "{id}: {e}");
        assert!(!qgail_core::tasks::is_sensor(id), "{id}");
    }
    assert!(!qgail_core::tasks::is_sensor("sensor-dephasingT10"));
    assert!(!qgail_core::tasks::is_sensor("CartPole-v1"));
}
