//! Random named gates (the ones lowered onto primitives, `quantum::lower`) for the random
//! circuits of the property tests.

use num_complex::Complex64 as C64;
use qgail_core::quantum::{Angle, Axis, Circuit, Fixed1, Gate, Observable, Scale};
use rand::Rng as _;

/// A random d×d unitary: Gram–Schmidt on the rows of a random complex matrix.
pub fn random_unitary(rng: &mut qgail_core::rng::Rng, d: usize) -> Vec<C64> {
    let mut m: Vec<C64> = (0..d * d)
        .map(|_| C64::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)))
        .collect();
    for r in 0..d {
        for p in 0..r {
            let dot: C64 = (0..d).map(|k| m[p * d + k].conj() * m[r * d + k]).sum();
            for k in 0..d {
                let v = m[p * d + k];
                m[r * d + k] -= dot * v;
            }
        }
        let norm = (0..d).map(|k| m[r * d + k].norm_sqr()).sum::<f64>().sqrt();
        for k in 0..d {
            m[r * d + k] /= norm;
        }
    }
    m
}

/// One random named gate on qubit `q` (and `r` ≠ `q` when `two`), its angles from `angle`.
pub fn random_named_gate(
    rng: &mut qgail_core::rng::Rng,
    q: usize,
    r: usize,
    two: bool,
    angle: &mut dyn FnMut(&mut qgail_core::rng::Rng) -> Angle,
) -> Gate {
    let axis = [Axis::X, Axis::Y, Axis::Z][rng.random_range(0..3)];
    let pick = rng.random_range(0..if two { 8 } else { 4 });
    match pick {
        0 => Gate::Euler {
            q,
            angles: [angle(rng), angle(rng), angle(rng)],
        },
        1 => Gate::Phase(q, angle(rng)),
        2 => Gate::Fixed(Fixed1::ALL[rng.random_range(0..6)], q),
        3 => {
            let m = random_unitary(rng, 2);
            Gate::Unitary1 {
                q,
                m: [m[0], m[1], m[2], m[3]],
            }
        }
        4 | 5 => Gate::Controlled {
            axis,
            c: q,
            t: r,
            angle: angle(rng),
        },
        6 => Gate::Ising {
            axis: [Axis::X, Axis::Y][rng.random_range(0..2)],
            a: q,
            b: r,
            angle: angle(rng),
        },
        _ => {
            let m = random_unitary(rng, 4);
            Gate::Unitary2 {
                a: q,
                b: r,
                m: std::array::from_fn(|k| m[k]),
            }
        }
    }
}

/// A random circuit of mostly named gates on `n` qubits.
#[allow(dead_code)] // not every test binary that includes this module draws circuits
pub fn random_named_circuit(seed: u64, n: usize, gates: usize) -> Circuit {
    let mut rng = qgail_core::rng::rng(seed);
    let (np, ni) = (4, 2);
    let mut angle = |rng: &mut qgail_core::rng::Rng| match rng.random_range(0..4) {
        0 => Angle::Const(rng.random_range(-3.0..3.0)),
        1 => Angle::Input {
            input: rng.random_range(0..ni),
            scale: Scale::Fixed(rng.random_range(-2.0..2.0)),
        },
        2 => Angle::Input {
            input: rng.random_range(0..ni),
            scale: Scale::Param(rng.random_range(0..np)),
        },
        _ => Angle::Param(rng.random_range(0..np)),
    };
    let mut list = Vec::new();
    for _ in 0..gates {
        let q = rng.random_range(0..n);
        let r = (q + rng.random_range(1..n)) % n;
        list.push(if rng.random_range(0..5) == 0 {
            Gate::Rot {
                axis: Axis::Y,
                q,
                angle: angle(&mut rng),
            }
        } else {
            random_named_gate(&mut rng, q, r, true, &mut angle)
        });
    }
    let obs = vec![
        Observable::parse("Z0 + 0.5*X1", n).unwrap(),
        Observable::parse(&format!("Y{} Z0 + -0.3*X0", n - 1), n).unwrap(),
    ];
    Circuit::from_gates(n, ni, np, list, obs, Vec::new()).unwrap()
}

/// Random parameters, inputs (a batch of `b`) and cotangents for circuit `c`.
#[allow(dead_code)]
pub fn values(c: &Circuit, seed: u64, b: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut rng = qgail_core::rng::stream(seed, 3);
    let p: Vec<f64> = (0..c.num_params())
        .map(|_| rng.random_range(-3.2..3.2))
        .collect();
    let x: Vec<f64> = (0..b * c.num_inputs())
        .map(|_| rng.random_range(-2.0..2.0))
        .collect();
    let cot: Vec<f64> = (0..b * c.num_outputs())
        .map(|_| rng.random_range(-1.0..1.0))
        .collect();
    (p, x, cot)
}
