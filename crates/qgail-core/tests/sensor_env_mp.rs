//! The two-parameter sensor environment (`sensor-dephasing-mp`): eq 33 on the effective
//! information `F_W = 1/Tr(W F⁻¹)` (W = I), its agreement with the library's QFI matrix, the
//! snapshot round trip, and the one-parameter ids left as they were.

use qgail_core::envs::{Action, Env, Space};
use qgail_core::sensor::mp::{grape_mp, weighted_bound, MpSensor, Params};
use qgail_core::sensor::{make_env, ControlTask, GrapeOptions};

#[test]
fn reward_is_eq_33_on_the_inverse_bound() {
    let mut env = make_env("sensor-dephasing-mp").unwrap();
    assert!(matches!(env.observation_space(), Space::Box { ref low, .. } if low.len() == 8));
    assert!(matches!(env.action_space(), Space::Box { ref low, .. } if low.len() == 3));
    let task: MpSensor = env.mp().expect("an -mp task").clone();
    assert_eq!(task.params(), Params::OmegaEta);
    let mut opts = GrapeOptions {
        restarts: 1,
        ..GrapeOptions::default()
    };
    opts.lbfgs.max_iter = 30;
    let g = grape_mp(&task, &opts, &|_| {}).unwrap();
    let f_nc = env.no_control_qfi().to_vec();
    let (xi, c) = (env.config().xi, env.config().final_factor);
    env.reset(None).unwrap();
    let steps = g.controls.len();
    let mut last = 0.0;
    for (k, u) in g.controls.iter().enumerate() {
        let s = env.step(&Action::Continuous(u.clone())).unwrap();
        let f = s.info.qfi.unwrap();
        let mut want = 10.0 * (f - xi * f_nc[k]) / f_nc[k];
        if k + 1 == steps {
            want *= c;
        }
        assert!(
            (s.reward - want).abs() < 1e-12 * want.abs().max(1.0),
            "step {k}"
        );
        assert_eq!(s.truncated, k + 1 == steps);
        last = f;
    }
    // The last step's F_W is 1/Tr(W F⁻¹) of GRAPE's controls.
    assert!(
        (last - 1.0 / g.bound).abs() < 1e-10 * last,
        "{last} vs {}",
        1.0 / g.bound
    );
    // And F_nc at T is the uncontrolled bound's inverse.
    let zeros = vec![0.0; steps * task.sensor().n_controls()];
    let nc = task.final_state(&zeros).unwrap();
    let nc_bound = weighted_bound(&nc.fisher.f, task.weights(), "QFI matrix").unwrap();
    assert!((f_nc[steps - 1] - 1.0 / nc_bound).abs() < 1e-10 * f_nc[steps - 1]);
}

#[test]
fn snapshot_restores_both_derivatives() {
    let mut env = make_env("sensor-dephasing-mp").unwrap();
    env.reset(None).unwrap();
    let u = Action::Continuous(vec![0.3, -0.2, -0.5]);
    for _ in 0..7 {
        env.step(&u).unwrap();
    }
    let snap = env.snapshot().unwrap();
    let a: Vec<f64> = (0..5).map(|_| env.step(&u).unwrap().reward).collect();
    env.restore(&snap).unwrap();
    let b: Vec<f64> = (0..5).map(|_| env.step(&u).unwrap().reward).collect();
    assert_eq!(a, b);
    // A one-parameter snapshot (half the length) is refused.
    let mut one = make_env("sensor-dephasing").unwrap();
    one.reset(None).unwrap();
    assert!(env
        .restore(&{
            let mut s = one.snapshot().unwrap();
            s.id = "sensor-dephasing-mp".into();
            s
        })
        .is_err());
}

#[test]
fn one_parameter_ids_have_no_mp_task() {
    for id in ["sensor-dephasing", "sensor-emission-n2"] {
        assert!(make_env(id).unwrap().mp().is_none());
    }
    assert!(make_env("sensor-emission-n2-mp").unwrap().mp().is_some());
}
