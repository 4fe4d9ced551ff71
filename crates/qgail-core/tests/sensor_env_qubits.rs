//! The sensor environment on n qubits (`sensor-dephasing-n2`, …): the one-qubit ids are
//! today's sensor to the last digit, and the n-qubit environment's observations, actions and
//! eq 33 rewards agree with the library's n-qubit QFI and with GRAPE.

use qgail_core::envs::{Action, Env, EnvError, Space};
use qgail_core::sensor::{
    grape, make_env, no_control_qfi, qfi_trajectory, GrapeOptions, Noise, SensorConfig,
};

fn replay(env: &mut dyn Env, controls: &[Vec<f64>]) -> Vec<(f64, f64)> {
    env.reset(None).unwrap();
    controls
        .iter()
        .map(|u| {
            let s = env.step(&Action::Continuous(u.clone())).unwrap();
            (s.reward, s.info.qfi.unwrap())
        })
        .collect()
}

/// The one-qubit ids run the paper's sensor: the environment built from the id gives, bit for
/// bit, the QFI of the one-qubit library path (`SensorConfig`, not the n-qubit model), and
/// GRAPE's controls replayed in it reach today's optima (15.2186 dephasing, 16.1768 emission).
#[test]
fn one_qubit_ids_are_todays_sensor() {
    for (id, noise, optimum) in [
        ("sensor-dephasing", Noise::dephasing(), 15.2186),
        ("sensor-emission", Noise::emission(), 16.1768),
    ] {
        let mut env = make_env(id).unwrap();
        assert_eq!(env.sensor().qubits(), 1);
        let cfg = SensorConfig::with_noise(noise);
        assert_eq!(env.config(), &cfg);
        let r = grape(&cfg, &GrapeOptions::default()).unwrap();
        assert!((r.qfi - optimum).abs() < 5e-5, "{id}: {}", r.qfi);
        let lib = qfi_trajectory(&cfg, &r.controls).unwrap();
        let got = replay(&mut env, &r.controls);
        for (k, (want, (_, f))) in lib.iter().zip(&got).enumerate() {
            assert_eq!(f.to_bits(), want.to_bits(), "{id} step {k}");
        }
        assert_eq!(got.last().unwrap().1.to_bits(), r.qfi.to_bits(), "{id}");
        assert_eq!(env.no_control_qfi(), &no_control_qfi(&cfg).unwrap()[..]);
    }
    for id in ["sensor-dephasing-n1", "sensor-emission-n1-T10"] {
        let e = make_env(id).err().unwrap().to_string();
        assert!(e.contains("write this task as `sensor-"), "{id}: {e}");
    }
}

#[test]
fn two_qubit_observation_and_actions() {
    let mut env = make_env("sensor-dephasing-n2").unwrap();
    assert_eq!((env.id(), env.steps()), ("sensor-dephasing-n2", 50));
    assert_eq!(env.observation_space().dim(), 32);
    assert_eq!(
        env.action_space(),
        Space::Box {
            low: vec![-4.0; 7],
            high: vec![4.0; 7]
        }
    );
    let obs = env.reset(None).unwrap();
    // |+⟩|+⟩: every entry of ρ is 1/4, no imaginary parts.
    assert!(
        obs[..16].iter().all(|&x| (x - 0.25).abs() < 1e-15),
        "{obs:?}"
    );
    assert!(obs[16..].iter().all(|&x| x.abs() < 1e-15), "{obs:?}");
    let u = vec![0.3, -1.0, 2.0, 0.5, 0.1, -0.4, 1.5];
    let a = env.step(&Action::Continuous(u.clone())).unwrap();
    let o = &a.observation;
    let re = |i: usize, j: usize| o[4 * i + j];
    let im = |i: usize, j: usize| o[16 + 4 * i + j];
    let trace: f64 = (0..4).map(|i| re(i, i)).sum();
    assert!((trace - 1.0).abs() < 1e-12, "{trace}");
    for i in 0..4 {
        assert!(im(i, i).abs() < 1e-12);
        for j in 0..4 {
            assert!((re(i, j) - re(j, i)).abs() < 1e-12 && (im(i, j) + im(j, i)).abs() < 1e-12);
        }
    }
    // The coupling is clipped to the bound like every other amplitude.
    let mut clipped = u.clone();
    clipped[6] = 40.0;
    let mut env2 = make_env("sensor-dephasing-n2").unwrap();
    env2.reset(None).unwrap();
    let mut at_bound = u.clone();
    at_bound[6] = 4.0;
    let b = env2.step(&Action::Continuous(clipped)).unwrap();
    env2.reset(None).unwrap();
    assert_eq!(b, env2.step(&Action::Continuous(at_bound)).unwrap());
    let e = env.step(&Action::Continuous(vec![0.0; 3])).unwrap_err();
    assert!(matches!(e, EnvError::InvalidAction { .. }), "{e}");
    assert!(e.to_string().contains("expected 7 amplitudes"), "{e}");
    // Snapshots restore the two-qubit state.
    let snap = env.snapshot().unwrap();
    let next = env.step(&Action::Continuous(u.clone())).unwrap();
    env.restore(&snap).unwrap();
    assert_eq!(env.step(&Action::Continuous(u)).unwrap(), next);
    let em = make_env("sensor-emission-n3-ghz").unwrap();
    assert_eq!(em.observation_space().dim(), 128);
    assert_eq!(em.action_space().dim(), 3 * 2 + 2);
}

/// Eq 33 on two qubits: `r_k = 10 (F(k+1) − ξ F_nc(k+1)) / F_nc(k+1)` (× C on the last step)
/// with the two-qubit QFIs; and without control the two qubits are independent, so `F_nc`
/// is twice the one-qubit sensor's.
#[test]
fn two_qubit_rewards_are_eq_33_and_grape_replays() {
    let mut env = make_env("sensor-dephasing-n2").unwrap();
    let one = make_env("sensor-dephasing").unwrap();
    for (a, b) in env.no_control_qfi().iter().zip(one.no_control_qfi()) {
        assert!((a - 2.0 * b).abs() < 1e-10 * a, "{a} vs 2 × {b}");
    }
    let controls: Vec<Vec<f64>> = (0..50)
        .map(|k| {
            (0..7)
                .map(|j| ((k * 3 + j * 5) as f64 * 0.29).sin() * 2.5)
                .collect()
        })
        .collect();
    let f = qfi_trajectory(env.sensor(), &controls).unwrap();
    let f_nc = env.no_control_qfi().to_vec();
    for (k, (r, q)) in replay(&mut env, &controls).into_iter().enumerate() {
        let mut want = 10.0 * (f[k] - 1.001 * f_nc[k]) / f_nc[k];
        if k == 49 {
            want *= 10.0;
        }
        assert_eq!(q.to_bits(), f[k].to_bits(), "step {k}");
        assert!(
            (r - want).abs() < 1e-12 * want.abs().max(1.0),
            "step {k}: {r} vs {want}"
        );
    }
    let mut opts = GrapeOptions {
        restarts: 1,
        ..GrapeOptions::default()
    };
    opts.lbfgs.max_iter = 30;
    let g = grape(env.sensor(), &opts).unwrap();
    let last = replay(&mut env, &g.controls).last().unwrap().1;
    assert!((last - g.qfi).abs() < 1e-12 * g.qfi, "{last} vs {}", g.qfi);
    assert!(
        g.qfi > 2.0 * 15.0,
        "two-qubit GRAPE at 30 iterations: {}",
        g.qfi
    );
}
