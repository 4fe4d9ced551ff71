//! Shared by the `noise_*` tests: a proptest strategy for random circuits over every gate
//! kind and angle kind, with parameter values and two input rows.

#![allow(dead_code)]

use proptest::prelude::*;
use qgail_core::quantum::{Angle, Axis, Circuit, Gate, Observable, Scale};

/// A circuit with values to evaluate it at.
#[derive(Clone, Debug)]
pub struct Case {
    pub circuit: Circuit,
    pub params: Vec<f64>,
    pub inputs: Vec<f64>,
    pub batch: usize,
}

fn angle(kind: u8, v: f64, p: usize, i: usize, ni: usize) -> Angle {
    match kind {
        0 => Angle::Const(v),
        1 if ni > 0 => Angle::Input {
            input: i,
            scale: Scale::Fixed(v),
        },
        2 if ni > 0 => Angle::Input {
            input: i,
            scale: Scale::Param(p),
        },
        _ => Angle::Param(p),
    }
}

/// Gate `kind` 0–7 (rx ry rz h x cz cx rzz) on `q` and, for two-qubit kinds, on the
/// qubit `other` steps after it (a one-qubit circuit gets RX instead).
fn gate(kind: u8, q: usize, other: usize, n: usize, a: Angle) -> Gate {
    let r = (q + 1 + other) % n;
    let axis = [Axis::X, Axis::Y, Axis::Z][kind as usize % 3];
    match kind {
        3 => Gate::H(q),
        4 => Gate::X(q),
        5 if n > 1 => Gate::Cz(q, r),
        6 if n > 1 => Gate::Cnot(q, r),
        7 if n > 1 => Gate::Rzz(q, r, a),
        _ => Gate::Rot { axis, q, angle: a },
    }
}

fn observable(terms: &[(f64, Vec<u8>)], n: usize) -> Observable {
    let text: Vec<String> = terms
        .iter()
        .map(|(c, letters)| {
            let s: String = letters
                .iter()
                .map(|&l| ['I', 'X', 'Y', 'Z'][l as usize])
                .collect();
            format!("{c}*{s}")
        })
        .collect();
    Observable::parse(&text.join(" + "), n).unwrap()
}

/// Random circuits on 1–`max_qubits` qubits, up to `max_gates` gates, 1–3 observables.
pub fn cases(max_qubits: usize, max_gates: usize) -> impl Strategy<Value = Case> {
    (1..=max_qubits, 0usize..=2, 1usize..=4).prop_flat_map(move |(n, ni, np)| {
        let one = (
            0u8..8,
            0..n,
            0..n.max(2) - 1,
            0u8..4,
            -3.0..3.0f64,
            0..np,
            0..ni.max(1),
        );
        let term = (-1.5..1.5f64, prop::collection::vec(0u8..4, n));
        (
            prop::collection::vec(one, 1..max_gates),
            prop::collection::vec(prop::collection::vec(term, 1..3), 1..4),
            prop::collection::vec(-3.0..3.0f64, np),
            prop::collection::vec(-2.0..2.0f64, 2 * ni),
        )
            .prop_map(move |(gs, obs, params, inputs)| {
                let gates = gs
                    .iter()
                    .map(|&(k, q, o, ak, v, p, i)| gate(k, q, o, n, angle(ak, v, p, i, ni)))
                    .collect();
                let observables = obs.iter().map(|t| observable(t, n)).collect();
                let circuit =
                    Circuit::from_gates(n, ni, np, gates, observables, Vec::new()).unwrap();
                Case {
                    circuit,
                    params,
                    inputs,
                    batch: 2,
                }
            })
    })
}
