//! Cross-check of the sensor dynamics against QuTiP's `mesolve`: ρ(T) of the one- and
//! two-qubit dephasing (eq 34) and emission (eq 37) models under fixed piecewise-constant
//! controls, recorded once by `scripts/qutip_sensor_reference.py` into
//! `tests/data/qutip_sensor_reference.json` (the script writes the models out from the paper
//! with numpy matrices, independently of this crate).
//!
//! Tolerance: QuTiP integrates each step with an adaptive ODE solver at atol 1e-12 and
//! rtol 1e-10; over 50 steps its error is of order 1e-9 per entry, while the Rust propagation
//! is exact to rounding (exponentials to 1e-16 per step). 1e-8 on every entry of ρ(T) leaves
//! a margin of ten over the solver's error and is still far below any modelling mistake (a
//! wrong rate, sign or ordering changes entries by 1e-3 or more).

use qgail_core::sensor::{ControlTask, MultiQubitConfig, MultiQubitSensor, Noise, SensorConfig};

const TOL: f64 = 1e-8;

#[test]
fn rho_at_t_matches_qutip_mesolve() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/qutip_sensor_reference.json"
    ))
    .expect("reference file");
    let json: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
    let cases = json["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 4);
    for case in cases {
        let noise = Noise::from_name(case["noise"].as_str().unwrap()).unwrap();
        let qubits = case["qubits"].as_u64().unwrap() as usize;
        let sensor = MultiQubitSensor::new(MultiQubitConfig {
            base: SensorConfig::with_noise(noise),
            qubits,
            ..MultiQubitConfig::default()
        })
        .unwrap();
        let controls: Vec<f64> = case["controls"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|row| row.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()))
            .collect();
        let steps = sensor.steps().unwrap();
        assert_eq!(controls.len(), steps * sensor.n_controls());
        let rho = sensor
            .dynamics()
            .unwrap()
            .final_state(&controls, steps)
            .unwrap()
            .rho;
        let entry = |part: &str, i: usize, j: usize| case[part][i][j].as_f64().unwrap();
        let mut worst = 0.0f64;
        for i in 0..rho.nrows() {
            for j in 0..rho.ncols() {
                worst = worst
                    .max((rho[(i, j)].re - entry("rho_re", i, j)).abs())
                    .max((rho[(i, j)].im - entry("rho_im", i, j)).abs());
            }
        }
        assert!(
            worst < TOL,
            "{} n={qubits}: max |Δρ| = {worst:e}",
            case["noise"]
        );
        eprintln!("{} n={qubits}: max |Δρ| = {worst:.2e}", case["noise"]);
    }
}
