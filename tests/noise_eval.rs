//! Noisy evaluation of a trained run (`qgail eval --noise`, `device::QuantumRun::noisy`,
//! `qgail noise-study`): at zero noise it equals the plain evaluation exactly; under strong
//! depolarizing the CartPole policy's expectations obey the closed-form contraction bound
//! and its actions become uniform.

mod policy_common;

use candle_core::{DType, Device, Tensor};
use policy_common::{cartpole_run, ok, probabilities};
use qgail::device::QuantumRun;
use qgail_core::envs::Action;
use qgail_core::noise::{NoiseModel, Simulation};

/// The line before the `, noise …` suffix.
fn result_line(out: &str) -> String {
    let line = out.lines().last().unwrap();
    line.split(", noise ").next().unwrap().to_string()
}

#[test]
fn zero_noise_evaluation_equals_the_plain_one() {
    let dir = tempfile::tempdir().unwrap();
    let run = cartpole_run(dir.path(), &[]);
    let plain = ok(&["eval", "--run", &run, "--episodes", "4"]);
    assert!(plain.contains("mean return"), "{plain}");
    for noise in ["none", "depolarizing:0,amplitude-damping:0,readout:0"] {
        let noisy = ok(&["eval", "--run", &run, "--episodes", "4", "--noise", noise]);
        assert!(noisy.contains(", noise "), "{noisy}");
        assert_eq!(result_line(&noisy), result_line(&plain), "--noise {noise}");
    }
}

/// CartPole states visited by random actions.
fn cartpole_states(n: usize) -> Tensor {
    let mut env = qgail_core::tasks::make("CartPole-v1").unwrap();
    let (mut o, mut rows) = (env.reset(Some(3)).unwrap(), Vec::new());
    for t in 0..n {
        rows.extend(o.iter().copied());
        let s = env.step(&Action::Discrete(t % 3 % 2)).unwrap();
        o = if s.terminated || s.truncated {
            env.reset(Some(t as u64)).unwrap()
        } else {
            s.observation
        };
    }
    Tensor::from_vec(rows, (n, 4), &Device::Cpu).unwrap()
}

/// After the last gate on an observable's support, depolarizing of rate p multiplies that
/// Pauli string's expectation by (1 − p), and nothing later touches it, so
/// |h_k| ≤ (1 − p) Σ_t |c_kt| (docs/noise.md). With β and w this bounds |π(a|s) − 1/2|.
#[test]
fn strong_depolarizing_makes_the_cartpole_policy_near_random() {
    let dir = tempfile::tempdir().unwrap();
    // More training steps so that the noiseless policy is clearly not uniform.
    let extra = ["iterations=4", "steps_per_iter=256"];
    let run = cartpole_run(dir.path(), &extra);
    let qr = QuantumRun::open(std::path::Path::new(&run)).unwrap();
    let obs = cartpole_states(64);
    let x = qr
        .parts
        .circuit_inputs(&obs.to_dtype(DType::F32).unwrap())
        .unwrap();
    let w = qr.parts.readout().unwrap();
    let beta = match qr.parts.head() {
        qgail_core::policy::quantum::Head::Softmax { beta } => *beta,
        h => panic!("{h:?}"),
    };
    let obs_norms: Vec<f64> = qr
        .parts
        .circuit()
        .observables()
        .iter()
        .map(|o| o.terms.iter().map(|(c, _)| c.abs()).sum())
        .collect();
    // |logit_1 − logit_0| ≤ β Σ_k |h_k| |w_k1 − w_k0|, and |π − 1/2| ≤ tanh(that / 2) / 2.
    let bound = |p: f64| {
        let d: f64 = obs_norms
            .iter()
            .zip(&w)
            .map(|(n, wk)| (1.0 - p) * n * (wk[1] - wk[0]).abs())
            .sum();
        0.5 * (0.5 * beta * d).tanh()
    };
    let dev = |pr: &[Vec<f64>]| pr.iter().map(|r| (r[0] - 0.5).abs()).fold(0.0, f64::max);
    let plain = dev(&probabilities(qr.run.policy.as_ref(), &obs));
    let p = 0.9;
    assert!(
        plain > 1.5 * bound(p),
        "the noiseless policy is already near uniform: {plain} vs {}",
        bound(p)
    );

    let noisy = qr.noisy(
        NoiseModel::parse("depolarizing:0.9").unwrap(),
        Simulation::density_matrix(),
    );
    let h: Vec<Vec<f64>> = noisy
        .expectations(&x)
        .unwrap()
        .to_dtype(DType::F64)
        .unwrap()
        .to_vec2()
        .unwrap();
    for row in &h {
        for (hk, n) in row.iter().zip(&obs_norms) {
            assert!(
                hk.abs() <= (1.0 - p) * n + 1e-12,
                "|h| = {} over (1 − p)·{n}",
                hk.abs()
            );
        }
    }
    let d = dev(&probabilities(&noisy, &obs));
    assert!(
        d <= bound(p) + 1e-6,
        "max |π − 1/2| = {d} over the bound {}",
        bound(p)
    );

    // Full depolarizing: every expectation is 0, every action equally likely.
    let full = qr.noisy(
        NoiseModel::parse("depolarizing:1").unwrap(),
        Simulation::density_matrix(),
    );
    assert!(dev(&probabilities(&full, &obs)) < 1e-6);
}

#[test]
fn noise_study_writes_the_plot_and_a_table_whose_zero_point_is_the_noiseless_level() {
    let dir = tempfile::tempdir().unwrap();
    let run_s = cartpole_run(dir.path(), &[]);
    let png = dir.path().join("study.png");
    let png_s = png.display().to_string();
    let args = [
        "noise-study",
        "--run",
        &run_s,
        "--out",
        &png_s,
        "--strengths",
        "0,0.5",
        "--shots",
        "20",
        "--episodes",
        "3",
    ];
    ok(&args);
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
    let csv = std::fs::read_to_string(png.with_extension("csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let names: Vec<&str> = rows.iter().map(|r| r[0]).collect();
    assert_eq!(
        names,
        [
            "noiseless",
            "random",
            "depolarizing",
            "depolarizing",
            "shots"
        ],
        "{csv}"
    );
    assert_eq!(rows[2][1], "0");
    assert_eq!(
        rows[2][2..],
        rows[0][2..],
        "strength 0 is the noiseless level: {csv}"
    );
}
