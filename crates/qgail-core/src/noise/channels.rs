//! The channels as Kraus operators and as direct updates of a density matrix.
//!
//! Layout of ρ (n qubits, dim = 2ⁿ): row-major, `rho[r·dim + c] = ⟨r|ρ|c⟩`, i.e. one vector
//! over 2n bits with the row index in bits n..2n and the column index in bits 0..n.
//! [`depolarize`] and [`damp`] are the fast kernels; [`apply_kraus_dense`] is the plain
//! reference Σ_k K_k ρ K_k† with dense dim×dim matrices, the oracle of their tests.
//! The maths is in `notes.md`.

use num_complex::Complex64 as C64;

/// A dense d×d matrix, row-major.
pub type Matrix = Vec<C64>;

fn c(re: f64) -> C64 {
    C64::new(re, 0.0)
}

/// The single-qubit Paulis I, X, Y, Z (row-major 2×2).
fn pauli(i: usize) -> [C64; 4] {
    let (o, z, im) = (c(1.0), c(0.0), C64::new(0.0, 1.0));
    match i {
        0 => [o, z, z, o],
        1 => [z, o, o, z],
        2 => [z, -im, im, z],
        _ => [o, z, z, -o],
    }
}

/// Kraus operators of the depolarizing channel of rate `p` on `arity` (1 or 2) qubits,
/// ρ ↦ (1 − p) ρ + p Tr(ρ) I/d: every Pauli string P of the d² (I included) with weight
/// p/d², plus 1 − p on I. The first gate qubit is the low bit of the d×d index.
pub fn depolarizing_kraus(p: f64, arity: usize) -> Vec<Matrix> {
    let d = 1usize << arity;
    let n_p = d * d;
    (0..n_p)
        .map(|idx| {
            let w = if idx == 0 {
                1.0 - p + p / n_p as f64
            } else {
                p / n_p as f64
            };
            let mut m = vec![c(0.0); d * d];
            for (row, col) in (0..d).flat_map(|r| (0..d).map(move |c| (r, c))) {
                let mut v = c(w.sqrt());
                for q in 0..arity {
                    let pq = pauli((idx >> (2 * q)) & 3);
                    v *= pq[((row >> q) & 1) * 2 + ((col >> q) & 1)];
                }
                m[row * d + col] = v;
            }
            m
        })
        .collect()
}

/// Kraus operators of amplitude damping γ: K₀ = diag(1, √(1−γ)), K₁ = √γ |0⟩⟨1|.
pub fn damping_kraus(g: f64) -> Vec<Matrix> {
    let z = c(0.0);
    vec![
        vec![c(1.0), z, z, c((1.0 - g).sqrt())],
        vec![z, c(g.sqrt()), z, z],
    ]
}

/// The sub-masks of `mask` (all index offsets of the qubits in it), ascending.
fn sub_masks(qubits: &[usize]) -> Vec<usize> {
    (0..1usize << qubits.len())
        .map(|i| {
            qubits
                .iter()
                .enumerate()
                .filter(|(j, _)| (i >> j) & 1 == 1)
                .map(|(_, q)| 1 << q)
                .sum()
        })
        .collect()
}

/// Depolarizing channel of rate `p` on `qubits` (1 or 2 distinct qubits):
/// ρ ↦ (1 − p) ρ + p Tr_qubits(ρ) ⊗ I/d.
pub fn depolarize(rho: &mut [C64], n: usize, qubits: &[usize], p: f64) {
    if p == 0.0 {
        return;
    }
    let dim = 1usize << n;
    let mask: usize = qubits.iter().map(|q| 1 << q).sum();
    let subs = sub_masks(qubits);
    let share = p / subs.len() as f64;
    for r in (0..dim).filter(|r| r & mask == 0) {
        for c in (0..dim).filter(|c| c & mask == 0) {
            let trace: C64 = subs.iter().map(|&i| rho[(r | i) * dim + (c | i)]).sum();
            for &i in &subs {
                for &j in &subs {
                    rho[(r | i) * dim + (c | j)] *= 1.0 - p;
                }
                rho[(r | i) * dim + (c | i)] += trace * share;
            }
        }
    }
}

/// Amplitude damping of rate `g` on qubit `q`: ρ₀₀ += γ ρ₁₁, ρ₁₁ ↦ (1−γ) ρ₁₁,
/// ρ₀₁, ρ₁₀ ↦ √(1−γ) ρ₀₁, √(1−γ) ρ₁₀ (indices: qubit q's row and column bits).
pub fn damp(rho: &mut [C64], n: usize, q: usize, g: f64) {
    if g == 0.0 {
        return;
    }
    let dim = 1usize << n;
    let b = 1usize << q;
    let s = (1.0 - g).sqrt();
    for r in (0..dim).filter(|r| r & b == 0) {
        for c in (0..dim).filter(|c| c & b == 0) {
            let e = rho[(r | b) * dim + (c | b)];
            rho[r * dim + c] += e * g;
            rho[(r | b) * dim + (c | b)] = e * (1.0 - g);
            rho[r * dim + (c | b)] *= s;
            rho[(r | b) * dim + c] *= s;
        }
    }
}

/// The adjoint (Heisenberg-picture) amplitude damping of rate `g` on qubit `q`, acting on
/// an observable Λ: A†(Λ) = K₀†ΛK₀ + K₁†ΛK₁, i.e. Λ₁₁ ↦ (1−γ) Λ₁₁ + γ Λ₀₀, Λ₀₀ unchanged,
/// Λ₀₁, Λ₁₀ ↦ √(1−γ) Λ₀₁, √(1−γ) Λ₁₀, so that Tr(Λ A(ρ)) = Tr(A†(Λ) ρ) (`gradient.md`).
/// The depolarizing channel is its own adjoint, so [`depolarize`] serves both pictures.
pub fn damp_adjoint(lam: &mut [C64], n: usize, q: usize, g: f64) {
    if g == 0.0 {
        return;
    }
    let dim = 1usize << n;
    let b = 1usize << q;
    let s = (1.0 - g).sqrt();
    for r in (0..dim).filter(|r| r & b == 0) {
        for c in (0..dim).filter(|c| c & b == 0) {
            let e = lam[r * dim + c];
            let one = &mut lam[(r | b) * dim + (c | b)];
            *one = *one * (1.0 - g) + e * g;
            lam[r * dim + (c | b)] *= s;
            lam[(r | b) * dim + c] *= s;
        }
    }
}

/// Reference: ρ ↦ Σ_k K_k ρ K_k† with each d×d Kraus operator (on `qubits`, the first
/// qubit the low bit) embedded as a dense dim×dim matrix. O(dim³) per operator.
pub fn apply_kraus_dense(rho: &mut [C64], n: usize, qubits: &[usize], kraus: &[Matrix]) {
    let dim = 1usize << n;
    let mask: usize = qubits.iter().map(|q| 1 << q).sum();
    let local = |x: usize| -> usize {
        qubits
            .iter()
            .enumerate()
            .map(|(j, q)| ((x >> q) & 1) << j)
            .sum()
    };
    let d = 1usize << qubits.len();
    let mut out = vec![c(0.0); dim * dim];
    for k in kraus {
        let full = |x: usize, y: usize| {
            if x & !mask == y & !mask {
                k[local(x) * d + local(y)]
            } else {
                c(0.0)
            }
        };
        for (r, cc) in (0..dim).flat_map(|r| (0..dim).map(move |c| (r, c))) {
            let mut v = c(0.0);
            for a in 0..dim {
                for b in 0..dim {
                    v += full(r, a) * rho[a * dim + b] * full(cc, b).conj();
                }
            }
            out[r * dim + cc] += v;
        }
    }
    rho.copy_from_slice(&out);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A random-looking valid density matrix: ρ = A A† / Tr(A A†).
    fn some_rho(n: usize) -> Vec<C64> {
        let dim = 1 << n;
        let a: Vec<C64> = (0..dim * dim)
            .map(|i| C64::new((i as f64 * 0.73).sin(), (i as f64 * 1.31).cos()))
            .collect();
        let mut rho = vec![c(0.0); dim * dim];
        for r in 0..dim {
            for cc in 0..dim {
                rho[r * dim + cc] = (0..dim)
                    .map(|k| a[r * dim + k] * a[cc * dim + k].conj())
                    .sum();
            }
        }
        let tr: f64 = (0..dim).map(|i| rho[i * dim + i].re).sum();
        rho.iter_mut().for_each(|v| *v /= tr);
        rho
    }

    fn max_diff(a: &[C64], b: &[C64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).norm())
            .fold(0.0, f64::max)
    }

    #[test]
    fn kernels_match_the_kraus_reference() {
        let n = 3;
        for (qubits, p) in [(vec![1], 0.3), (vec![2, 0], 0.45), (vec![0, 1], 1.0)] {
            let (mut fast, mut slow) = (some_rho(n), some_rho(n));
            depolarize(&mut fast, n, &qubits, p);
            apply_kraus_dense(&mut slow, n, &qubits, &depolarizing_kraus(p, qubits.len()));
            assert!(max_diff(&fast, &slow) < 1e-14, "depolarizing {qubits:?}");
        }
        for q in 0..n {
            let (mut fast, mut slow) = (some_rho(n), some_rho(n));
            damp(&mut fast, n, q, 0.37);
            apply_kraus_dense(&mut slow, n, &[q], &damping_kraus(0.37));
            assert!(max_diff(&fast, &slow) < 1e-14, "damping on {q}");
        }
    }

    /// Tr(A B) of two dim×dim matrices.
    fn trace_product(a: &[C64], b: &[C64], dim: usize) -> C64 {
        (0..dim)
            .flat_map(|r| (0..dim).map(move |k| (r, k)))
            .map(|(r, k)| a[r * dim + k] * b[k * dim + r])
            .sum()
    }

    #[test]
    fn adjoint_channels_are_the_duals_of_the_channels() {
        // Tr(Λ E(ρ)) = Tr(E†(Λ) ρ) for a Hermitian Λ (another valid ρ serves) and every ρ.
        let n = 3;
        let dim = 1 << n;
        let mut lam = some_rho(n);
        lam.iter_mut().for_each(|v| *v *= 5.0);
        for q in 0..n {
            let (mut rho, mut l) = (some_rho(n), lam.clone());
            let before = some_rho(n);
            damp(&mut rho, n, q, 0.37);
            damp_adjoint(&mut l, n, q, 0.37);
            let (lhs, rhs) = (
                trace_product(&lam, &rho, dim),
                trace_product(&l, &before, dim),
            );
            assert!((lhs - rhs).norm() < 1e-13, "damping on {q}: {lhs} vs {rhs}");
        }
        for (qubits, p) in [(vec![1], 0.3), (vec![2, 0], 0.45)] {
            let (mut rho, mut l) = (some_rho(n), lam.clone());
            let before = some_rho(n);
            depolarize(&mut rho, n, &qubits, p);
            depolarize(&mut l, n, &qubits, p);
            let (lhs, rhs) = (
                trace_product(&lam, &rho, dim),
                trace_product(&l, &before, dim),
            );
            assert!((lhs - rhs).norm() < 1e-13, "depolarizing {qubits:?}");
        }
    }

    #[test]
    fn kraus_sets_are_trace_preserving() {
        // Σ K†K = I.
        for ks in [
            depolarizing_kraus(0.2, 1),
            depolarizing_kraus(0.7, 2),
            damping_kraus(0.4),
        ] {
            let d = (ks[0].len() as f64).sqrt() as usize;
            for (i, j) in (0..d).flat_map(|i| (0..d).map(move |j| (i, j))) {
                let v: C64 = ks
                    .iter()
                    .flat_map(|k| (0..d).map(move |m| k[m * d + i].conj() * k[m * d + j]))
                    .sum();
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((v - c(want)).norm() < 1e-14);
            }
        }
    }
}
