//! Monte-Carlo trajectories (with and without shots) agree with the density matrix within
//! their reported standard error; that error matches the spread over seeds; results are
//! seeded and do not depend on the thread count.

mod noise_common;

use noise_common::{cases, Case};
use proptest::prelude::*;
use qgail_core::noise::{self, Method, NoiseModel, Simulation};
use qgail_core::quantum::AnsatzConfig;

const MODEL: &str = "depolarizing:0.08/0.15,amplitude-damping:0.1/0.2,readout:0.03";

fn model() -> NoiseModel {
    NoiseModel::parse(MODEL).unwrap()
}

/// |estimate − exact| within 5 standard errors, plus 5e-4: with T trajectories an event of
/// probability q that no trajectory saw biases the mean by at most ~2q(1 − q)^T ≤ 2/(eT),
/// which no spread can reveal (1e-4 at T = 20 000).
fn check(case: &Case, sim: &Simulation) -> Result<(), TestCaseError> {
    let Case {
        circuit: c,
        params,
        inputs,
        batch: b,
    } = case;
    let exact = noise::expectations(
        c,
        params,
        inputs,
        *b,
        &model(),
        &Simulation::density_matrix(),
    )
    .unwrap();
    let est = noise::estimate(c, params, inputs, *b, &model(), sim).unwrap();
    for (j, (e, x)) in est.values.iter().zip(&exact).enumerate() {
        let sigma = est.std_err[j];
        prop_assert!(
            (e - x).abs() <= 5.0 * sigma + 5e-4,
            "output {}: {:?} gives {} ± {} but the density matrix {}",
            j,
            sim.method(),
            e,
            sigma,
            x
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]

    #[test]
    fn trajectories_agree_with_the_density_matrix(case in cases(4, 16), seed in any::<u64>()) {
        check(&case, &Simulation::trajectories(20_000).unwrap().with_seed(seed))?;
        // Finite shots: on ρ, one trajectory per shot, and shots clustered on fewer trajectories.
        check(&case, &Simulation::density_matrix().with_shots(20_000).unwrap().with_seed(seed))?;
        check(&case, &Simulation::trajectories(20_000).unwrap().with_shots(20_000).unwrap().with_seed(seed))?;
        check(&case, &Simulation::trajectories(500).unwrap().with_shots(20_000).unwrap().with_seed(seed))?;
    }
}

/// Mean reported error and the standard deviation of the estimates over 40 seeds, under
/// strong noise (so that trajectories differ a lot and shots of one are correlated).
fn spread(sim: Simulation) -> (f64, f64) {
    let strong = NoiseModel::parse("depolarizing:0.2/0.3,amplitude-damping:0.2").unwrap();
    let c = AnsatzConfig::new(3, 2, "Z0 Z1 Z2").build().unwrap();
    let p = c.init_params(1);
    let x = [0.3, -0.7, 1.1];
    let runs: Vec<noise::Estimate> = (0..40)
        .map(|s| noise::estimate(&c, &p, &x, 1, &strong, &sim.with_seed(s)).unwrap())
        .collect();
    let mean = runs.iter().map(|e| e.values[0]).sum::<f64>() / 40.0;
    let var = runs
        .iter()
        .map(|e| (e.values[0] - mean).powi(2))
        .sum::<f64>()
        / 39.0;
    let reported = runs.iter().map(|e| e.std_err[0]).sum::<f64>() / 40.0;
    (reported, var.sqrt())
}

#[test]
fn reported_errors_match_the_spread_over_seeds() {
    // 40 seeds estimate a standard deviation to ~11 %; [0.6, 1.5] is a > 3σ band.
    for sim in [
        Simulation::trajectories(400).unwrap(),
        Simulation::density_matrix().with_shots(400).unwrap(),
        // 20 shots per trajectory: correlated shots, the cluster-robust error.
        Simulation::trajectories(20)
            .unwrap()
            .with_shots(400)
            .unwrap(),
    ] {
        let (reported, actual) = spread(sim);
        let ratio = reported / actual;
        assert!(
            (0.6..1.5).contains(&ratio),
            "{sim:?}: reported {reported}, spread {actual}"
        );
    }
}

#[test]
fn results_are_seeded_and_do_not_depend_on_thread_count() {
    let c = AnsatzConfig::new(4, 2, "Z0 Z1 Z2 Z3").build().unwrap();
    let p = c.init_params(3);
    let b = 5;
    let x: Vec<f64> = (0..b * 4).map(|i| (i as f64 * 0.61).cos()).collect();
    let sims = [
        Simulation::trajectories(300).unwrap().with_seed(9),
        Simulation::trajectories(150)
            .unwrap()
            .with_shots(1000)
            .unwrap()
            .with_seed(9),
        Simulation::density_matrix()
            .with_shots(1000)
            .unwrap()
            .with_seed(9),
    ];
    for sim in sims {
        let run = |t: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap();
            pool.install(|| noise::estimate(&c, &p, &x, b, &model(), &sim).unwrap())
        };
        let one = run(1);
        assert_eq!(one, run(3), "{sim:?}");
        let other = noise::estimate(&c, &p, &x, b, &model(), &sim.with_seed(10)).unwrap();
        assert_ne!(one.values, other.values, "{sim:?}: the seed must matter");
    }
    assert_eq!(Method::parse("trajectories:300").unwrap(), sims[0].method());
}

#[test]
fn trajectories_are_exact_without_noise() {
    let c = AnsatzConfig::new(3, 2, "Z0 Z1 + X2").build().unwrap();
    let p = c.init_params(2);
    let x = [0.2, 0.5, -0.4];
    let ideal = NoiseModel::ideal();
    let exact = noise::expectations(&c, &p, &x, 1, &ideal, &Simulation::density_matrix()).unwrap();
    let est = noise::estimate(
        &c,
        &p,
        &x,
        1,
        &ideal,
        &Simulation::trajectories(10).unwrap(),
    )
    .unwrap();
    assert!((est.values[0] - exact[0]).abs() < 1e-12);
    assert_eq!(est.std_err, vec![0.0]);
}
