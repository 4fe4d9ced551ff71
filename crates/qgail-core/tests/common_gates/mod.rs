//! Random named gates (the ones lowered onto primitives, `quantum::lower`) for the random
//! circuits of the property tests.

use num_complex::Complex64 as C64;
use qgail_core::quantum::{Angle, Axis, Fixed1, Gate};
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
