//! OpenQASM 2.0: a circuit bound to one input row, exported, parsed back and simulated,
//! gives the same expectations (noiseless and noisy) to 1e-12; the parser returns errors,
//! never panics, on arbitrary bytes and on damaged exports.

mod noise_common;

use noise_common::{cases, Case};
use proptest::prelude::*;
use qgail_core::noise::{self, NoiseModel, Simulation};
use qgail_core::quantum::{batch, qasm, AnsatzConfig, Circuit};

/// Expectations of row `i` of the original and of its parsed export.
fn round_trip(c: &Circuit, params: &[f64], x: &[f64], model: &NoiseModel) -> (Vec<f64>, Vec<f64>) {
    let text = qasm::to_qasm_with_header(c, params, x, "policy header\nbeta = 1").unwrap();
    let parsed = qasm::parse(&text).unwrap();
    assert_eq!(parsed.qubits, c.num_qubits());
    assert_eq!(parsed.gates.len(), c.gates().len());
    let back = parsed.circuit().unwrap();
    let sim = Simulation::density_matrix();
    let a = noise::expectations(c, params, x, 1, model, &sim).unwrap();
    let b = noise::expectations(&back, &[], &[], 1, model, &sim).unwrap();
    (a, b)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn export_parse_simulate_round_trips(case in cases(4, 24)) {
        let Case { circuit: c, params, inputs, .. } = case;
        let ni = c.num_inputs();
        let x = &inputs[..ni];
        for model in [NoiseModel::ideal(), NoiseModel::parse("depolarizing:0.05/0.1,amplitude-damping:0.02,readout:0.01").unwrap()] {
            let (a, b) = round_trip(&c, &params, x, &model);
            for (u, v) in a.iter().zip(&b) {
                prop_assert!((u - v).abs() < 1e-12, "original {} vs parsed {}", u, v);
            }
        }
    }

    #[test]
    fn parser_never_panics_on_bytes(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let _ = qasm::parse(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn parser_never_panics_on_damaged_exports(cuts in prop::collection::vec((any::<prop::sample::Index>(), 0u8..6, any::<char>()), 1..6)) {
        let c = AnsatzConfig::new(3, 2, "Z0 Z1 + 0.5*X2").build().unwrap();
        let mut text: Vec<char> = qasm::to_qasm(&c, &c.init_params(0), &[0.1, 0.2, 0.3]).unwrap().chars().collect();
        for (at, op, ch) in cuts {
            let i = at.index(text.len());
            match op {
                0 => { text.remove(i); }
                1 => text.insert(i, ch),
                2 => text[i] = ch,
                3 => text.insert(i, ['(', ')', ';', '[', ']', '-', '/', ','][i % 8]),
                4 => text.truncate(i),
                _ => text.insert(i, '('),
            }
            if text.is_empty() {
                text.push(';');
            }
        }
        let s: String = text.into_iter().collect();
        if let Ok(p) = qasm::parse(&s) {
            let _ = p.circuit();
        }
    }
}

#[test]
fn policy_circuit_round_trips_with_batch_forward() {
    // The CartPole preset's circuit shape: 4 qubits, 3 layers, CZ ring, Z1Z2Z3Z4.
    let c = AnsatzConfig::new(4, 3, "ZZZZ").build().unwrap();
    let p = c.init_params(4);
    let x = [0.02, -0.3, 0.05, 0.4];
    let mut want = [0.0];
    batch::forward(&c, &p, &x, 1, &mut want).unwrap();
    let text = qasm::to_qasm(&c, &p, &x).unwrap();
    assert!(text.contains("// observable 0: Z0 Z1 Z2 Z3"));
    let back = qasm::parse(&text).unwrap().circuit().unwrap();
    let mut got = [0.0];
    batch::forward(&back, &[], &[], 1, &mut got).unwrap();
    assert!(
        (got[0] - want[0]).abs() < 1e-12,
        "{} vs {}",
        got[0],
        want[0]
    );
    let header = qasm::to_qasm_with_header(&c, &p, &x, "readout weights: [1.0, -1.0]").unwrap();
    assert!(header.lines().nth(2) == Some("// readout weights: [1.0, -1.0]"));
}
