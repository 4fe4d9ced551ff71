//! The density-matrix simulator: equal to the state vector at zero noise on random
//! circuits, single- and two-qubit channels against closed forms, readout error on a
//! product state, the size bound.

mod noise_common;

use noise_common::{cases, Case};
use proptest::prelude::*;
use qgail_core::noise::{self, NoiseModel, Simulation};
use qgail_core::quantum::{batch, Angle, Axis, Circuit, Gate, Observable};

fn dm() -> Simulation {
    Simulation::density_matrix()
}

/// A circuit without inputs or parameters.
fn fixed(n: usize, gates: Vec<Gate>, obs: &[&str]) -> Circuit {
    let obs = obs
        .iter()
        .map(|t| Observable::parse(t, n).unwrap())
        .collect();
    Circuit::from_gates(n, 0, 0, gates, obs, vec![]).unwrap()
}

fn ry(q: usize, theta: f64) -> Gate {
    Gate::Rot {
        axis: Axis::Y,
        q,
        angle: Angle::Const(theta),
    }
}

fn run(c: &Circuit, model: &str, sim: &Simulation) -> noise::Estimate {
    let m = NoiseModel::parse(model).unwrap();
    noise::estimate(c, &[], &[], 1, &m, sim).unwrap()
}

fn assert_close(got: &[f64], want: &[f64], tol: f64) {
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() < tol, "output {k}: {g} vs closed form {w}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn density_matrix_equals_state_vector_at_zero_noise(case in cases(4, 24)) {
        let Case { circuit: c, params, inputs, batch: b } = case;
        let mut want = vec![0.0; b * c.num_outputs()];
        batch::forward(&c, &params, &inputs, b, &mut want).unwrap();
        let got = noise::expectations(&c, &params, &inputs, b, &NoiseModel::ideal(), &dm()).unwrap();
        for (g, w) in got.iter().zip(&want) {
            prop_assert!((g - w).abs() < 1e-12, "density matrix {} vs state vector {}", g, w);
        }
    }
}

#[test]
fn depolarizing_matches_closed_forms() {
    // X|0⟩ = |1⟩ then D^p: ⟨Z⟩ = −(1 − p).
    let c = fixed(1, vec![Gate::X(0)], &["Z0"]);
    assert_close(&run(&c, "depolarizing:0.3", &dm()).values, &[-0.7], 1e-15);
    // RY(θ)|0⟩ then D^p: ⟨Z⟩ = (1 − p) cos θ, ⟨X⟩ = (1 − p) sin θ, ⟨Y⟩ = 0.
    let t = 1.1f64;
    let c = fixed(1, vec![ry(0, t)], &["Z0", "X0", "Y0"]);
    let want = [0.75 * t.cos(), 0.75 * t.sin(), 0.0];
    assert_close(&run(&c, "depolarizing:0.25", &dm()).values, &want, 1e-15);
    // X on 0 (rate p₁), CNOT(0, 1) (rate p₂): ⟨Z1⟩ = −(1 − p₁)(1 − p₂), ⟨Z0 Z1⟩ = 1 − p₂.
    let c = fixed(
        2,
        vec![Gate::X(0), Gate::Cnot(0, 1)],
        &["Z1", "Z0 Z1", "Z0"],
    );
    let (p1, p2) = (0.1, 0.2);
    let want = [-(1.0 - p1) * (1.0 - p2), 1.0 - p2, -(1.0 - p1) * (1.0 - p2)];
    assert_close(&run(&c, "depolarizing:0.1/0.2", &dm()).values, &want, 1e-15);
}

#[test]
fn amplitude_damping_matches_closed_forms() {
    // From |1⟩: ⟨Z⟩ = 2γ − 1.
    let c = fixed(1, vec![Gate::X(0)], &["Z0"]);
    assert_close(
        &run(&c, "amplitude-damping:0.3", &dm()).values,
        &[-0.4],
        1e-15,
    );
    // From RY(θ)|0⟩: ⟨Z⟩ = 1 − 2(1 − γ) sin²(θ/2), ⟨X⟩ = √(1 − γ) sin θ.
    let (t, g) = (2.0f64, 0.36);
    let c = fixed(1, vec![ry(0, t)], &["Z0", "X0"]);
    let want = [
        1.0 - 2.0 * (1.0 - g) * (t / 2.0).sin().powi(2),
        0.8 * t.sin(),
    ];
    assert_close(
        &run(&c, "amplitude-damping:0.36", &dm()).values,
        &want,
        1e-15,
    );
    // Only after two-qubit gates: |11⟩ then CZ damps both qubits, ⟨Z0 Z1⟩ = (2γ − 1)².
    let c = fixed(
        2,
        vec![Gate::X(0), Gate::X(1), Gate::Cz(0, 1)],
        &["Z0", "Z0 Z1"],
    );
    let g = 0.2;
    let want = [2.0 * g - 1.0, (2.0 * g - 1.0) * (2.0 * g - 1.0)];
    assert_close(
        &run(&c, "amplitude-damping:0/0.2", &dm()).values,
        &want,
        1e-15,
    );
}

#[test]
fn readout_error_matches_the_closed_form_on_a_product_state() {
    let th = [0.4f64, 1.3, -2.2];
    let gates = th.iter().enumerate().map(|(q, &t)| ry(q, t)).collect();
    let c = fixed(3, gates, &["Z0 Z1 Z2", "Z1", "X0", "0.5*Z2 + 2*I"]);
    let r = 0.05f64;
    let f = 1.0 - 2.0 * r;
    let want = [
        f.powi(3) * th.iter().map(|t| t.cos()).product::<f64>(),
        f * th[1].cos(),
        f * th[0].sin(),
        0.5 * f * th[2].cos() + 2.0,
    ];
    assert_close(&run(&c, "readout:0.05", &dm()).values, &want, 1e-14);
    // With shots the same mean, within 5 reported standard errors, and the reported
    // error close to √((1 − ⟨P⟩²)/S) for the single strings.
    let shots = 20_000;
    let sim = dm().with_shots(shots).unwrap().with_seed(11);
    let e = run(&c, "readout:0.05", &sim);
    for (k, w) in want.iter().enumerate() {
        let (v, err) = (e.values[k], e.std_err[k]);
        assert!((v - w).abs() < 5.0 * err, "output {k}: {v} ± {err} vs {w}");
        if k < 3 {
            let theory = ((1.0 - w * w) / shots as f64).sqrt();
            assert!(
                (err / theory - 1.0).abs() < 0.05,
                "output {k}: error {err} vs {theory}"
            );
        }
    }
    assert_eq!(e, run(&c, "readout:0.05", &sim), "seeded");
}

#[test]
fn sizes_above_the_bound_are_refused_and_shapes_checked() {
    let c = fixed(11, vec![Gate::H(0)], &["Z0"]);
    let err = noise::expectations(&c, &[], &[], 1, &NoiseModel::ideal(), &dm()).unwrap_err();
    assert!(
        err.to_string()
            .contains("limited to 10 qubits (use trajectories)"),
        "{err}"
    );
    let traj = Simulation::trajectories(2).unwrap();
    let h = noise::expectations(&c, &[], &[], 1, &NoiseModel::ideal(), &traj).unwrap();
    assert!(h[0].abs() < 1e-12);
    let c = fixed(1, vec![Gate::H(0)], &["Z0"]);
    let err = noise::expectations(&c, &[0.5], &[], 1, &NoiseModel::ideal(), &dm()).unwrap_err();
    assert!(err.to_string().contains("wrong parameter count"), "{err}");
}
