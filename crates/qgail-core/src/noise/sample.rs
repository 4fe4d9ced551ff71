//! Measurement: readout error on exact expectations, and finite shots drawn from a final
//! state's outcome probabilities with readout bit flips.
//!
//! Terms are grouped into qubit-wise commuting measurement bases exactly as in
//! [`crate::quantum::shots`]; every group is measured once per shot. A qubit measured in
//! X is first rotated by H, one in Y by RZ(−π/2) then H (S†·H up to a global phase).

use rand::Rng as _;

use crate::quantum::gates::Gate;
use crate::quantum::observable::PauliString;
use crate::quantum::shots::Group;
use crate::quantum::Axis;

/// ⟨P⟩ as read out through symmetric bit flips of rate `r`: every measured bit of the
/// support flips the parity with probability r, so ⟨P⟩ is scaled by (1 − 2r)^|supp P|.
pub fn readout_factor(r: f64, p: &PauliString) -> f64 {
    (1.0 - 2.0 * r).powi((p.x | p.z).count_ones() as i32)
}

/// The gates (with angles) that rotate a group's measurement basis to Z.
pub(crate) fn basis_gates(basis: &[char]) -> Vec<(Gate, f64)> {
    let mut gs = Vec::new();
    for (q, b) in basis.iter().enumerate() {
        match b {
            'X' => gs.push((Gate::H(q), 0.0)),
            'Y' => {
                let angle = crate::quantum::Angle::Const(0.0);
                gs.push((
                    Gate::Rot {
                        axis: Axis::Z,
                        q,
                        angle,
                    },
                    -std::f64::consts::FRAC_PI_2,
                ));
                gs.push((Gate::H(q), 0.0));
            }
            _ => {}
        }
    }
    gs
}

/// Cumulative sums of outcome probabilities (tiny negative rounding clamped to 0).
pub(crate) fn cdf(probs: impl Iterator<Item = f64>, out: &mut Vec<f64>) {
    out.clear();
    let mut acc = 0.0;
    for p in probs {
        acc += p.max(0.0);
        out.push(acc);
    }
}

/// Bits of the qubits a group measures.
fn support(basis: &[char]) -> usize {
    basis
        .iter()
        .enumerate()
        .filter(|(_, b)| **b != 'I')
        .map(|(q, _)| 1 << q)
        .sum()
}

/// Draw one shot of every group from its outcome CDF, flip each measured bit with
/// probability `readout`, and add the shot's value Σ coef·(±1 parity) of every term into
/// `z[k]` (k = the term's observable).
pub(crate) fn draw_shot(
    groups: &[Group],
    cdfs: &[Vec<f64>],
    readout: f64,
    rng: &mut crate::rng::Rng,
    z: &mut [f64],
) {
    for ((basis, terms), cdf) in groups.iter().zip(cdfs) {
        let total = cdf.last().copied().unwrap_or(0.0);
        let u: f64 = rng.random::<f64>() * total;
        let mut x = cdf.partition_point(|&v| v <= u).min(cdf.len() - 1);
        if readout > 0.0 {
            let s = support(basis);
            for q in (0..basis.len()).filter(|q| (s >> q) & 1 == 1) {
                if rng.random::<f64>() < readout {
                    x ^= 1 << q;
                }
            }
        }
        for (k, coef, p) in terms {
            let odd = (x & (p.x | p.z)).count_ones() % 2 == 1;
            z[*k] += if odd { -coef } else { *coef };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantum::state::apply_gate;
    use num_complex::Complex64 as C64;

    #[test]
    fn basis_gates_map_x_and_y_eigenstates_to_zero() {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        // |+⟩ (X = +1) and |+i⟩ (Y = +1) must both end in |0⟩.
        for (letter, psi) in [
            ('X', [C64::new(h, 0.0), C64::new(h, 0.0)]),
            ('Y', [C64::new(h, 0.0), C64::new(0.0, h)]),
        ] {
            let mut phi = psi.to_vec();
            for (g, t) in basis_gates(&[letter]) {
                apply_gate(&mut phi, &g, t);
            }
            assert!((phi[0].norm_sqr() - 1.0).abs() < 1e-15, "{letter}");
        }
    }

    #[test]
    fn readout_flips_match_the_factor() {
        // One Z0 Z1 term on |00⟩: every shot reads parity +1 before flips.
        let p = PauliString { x: 0, z: 0b11 };
        let groups: Vec<Group> = vec![(vec!['Z', 'Z'], vec![(0, 1.0, p)])];
        let cdfs = vec![vec![1.0, 1.0, 1.0, 1.0]];
        let mut rng = crate::rng::rng(3);
        let (shots, r) = (200_000, 0.1);
        let mut z = [0.0];
        for _ in 0..shots {
            draw_shot(&groups, &cdfs, r, &mut rng, &mut z);
        }
        let mean = z[0] / shots as f64;
        // (1 − 2r)² = 0.64; σ ≤ 1/√shots.
        assert!((mean - readout_factor(r, &p)).abs() < 5.0 / (shots as f64).sqrt());
        assert!((readout_factor(r, &p) - 0.64).abs() < 1e-15);
    }
}
