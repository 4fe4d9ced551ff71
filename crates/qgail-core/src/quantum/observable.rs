//! Observables: weighted sums of Pauli strings (eq 5).
//!
//! Text form (used by specs and the CLI): terms joined by `+`, each an optional real
//! coefficient and `*`, then Pauli factors `X<q>`, `Y<q>`, `Z<q>` separated by spaces, e.g.
//! `"Z0 Z1 Z2 Z3"`, `"0.5*X0 Y1 + Z2"`. A compact form with one letter per qubit
//! (`"ZZZZ"`, `"IZXI"`, qubit 0 first) is accepted when its length equals the qubit count.

use num_complex::Complex64 as C64;

use super::QuantumError;

/// A Pauli string as bit masks over qubits: X on `x`, Z on `z` (Y where both are set).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PauliString {
    pub x: usize,
    pub z: usize,
}

impl PauliString {
    /// Number of Y factors.
    pub fn num_y(&self) -> u32 {
        (self.x & self.z).count_ones()
    }

    /// True when the string only has Z factors (diagonal in the computational basis).
    pub fn is_diagonal(&self) -> bool {
        self.x == 0
    }

    /// The Pauli letter on qubit `q` ('I', 'X', 'Y' or 'Z').
    pub fn letter(&self, q: usize) -> char {
        match ((self.x >> q) & 1, (self.z >> q) & 1) {
            (0, 0) => 'I',
            (1, 0) => 'X',
            (1, 1) => 'Y',
            _ => 'Z',
        }
    }

    /// Matrix element: `P|x⟩ = phase · |x ⊕ flip⟩`; returns the phase for basis state `x`.
    #[inline]
    pub fn phase(&self, x: usize) -> C64 {
        // X|b⟩=|1−b⟩, Z|b⟩=(−1)^b|b⟩, Y|b⟩=i(−1)^b|1−b⟩.
        let sign = if (x & self.z).count_ones() % 2 == 1 {
            -1.0
        } else {
            1.0
        };
        match self.num_y() % 4 {
            0 => C64::new(sign, 0.0),
            1 => C64::new(0.0, sign),
            2 => C64::new(-sign, 0.0),
            _ => C64::new(0.0, -sign),
        }
    }

    /// `out += coef · P ψ`.
    pub fn apply_add(&self, coef: f64, psi: &[C64], out: &mut [C64]) {
        for (x, &a) in psi.iter().enumerate() {
            out[x ^ self.x] += self.phase(x) * a * coef;
        }
    }

    /// `⟨ψ|P|ψ⟩` (real for a Hermitian P).
    pub fn expectation(&self, psi: &[C64]) -> f64 {
        psi.iter()
            .enumerate()
            .map(|(x, &a)| (psi[x ^ self.x].conj() * self.phase(x) * a).re)
            .sum()
    }

    /// Text form, e.g. `Z0 Z1`.
    pub fn to_text(&self, n: usize) -> String {
        let f: Vec<String> = (0..n)
            .filter(|&q| self.letter(q) != 'I')
            .map(|q| format!("{}{q}", self.letter(q)))
            .collect();
        if f.is_empty() {
            "I".into()
        } else {
            f.join(" ")
        }
    }
}

/// `O = Σ_j c_j P_j`, one entry of the vector **h** of eq 5.
#[derive(Clone, Debug, PartialEq)]
pub struct Observable {
    pub terms: Vec<(f64, PauliString)>,
}

impl Observable {
    /// Parse the text form for an `n`-qubit circuit.
    pub fn parse(text: &str, n: usize) -> Result<Self, QuantumError> {
        let bad = |why: String| QuantumError::Observable {
            text: text.to_string(),
            why,
        };
        let mut terms = Vec::new();
        for term in text.split('+') {
            let term = term.trim();
            if term.is_empty() {
                return Err(bad("empty term".into()));
            }
            let (coef, body) = match term.split_once('*') {
                Some((c, b)) => {
                    let c: f64 = c
                        .trim()
                        .parse()
                        .map_err(|_| bad(format!("bad coefficient `{}`", c.trim())))?;
                    if !c.is_finite() {
                        return Err(bad("coefficient is not finite".into()));
                    }
                    (c, b.trim())
                }
                None => (1.0, term),
            };
            terms.push((coef, parse_string(body, n).map_err(bad)?));
        }
        Ok(Self { terms })
    }

    /// One Pauli string with coefficient 1.
    pub fn single(p: PauliString) -> Self {
        Self {
            terms: vec![(1.0, p)],
        }
    }

    /// True when every term is diagonal.
    pub fn is_diagonal(&self) -> bool {
        self.terms.iter().all(|(_, p)| p.is_diagonal())
    }

    /// `⟨ψ|O|ψ⟩`.
    pub fn expectation(&self, psi: &[C64]) -> f64 {
        self.terms.iter().map(|(c, p)| c * p.expectation(psi)).sum()
    }

    /// The diagonal `d[x] = ⟨x|O|x⟩` of a diagonal observable.
    pub fn diagonal(&self, dim: usize) -> Vec<f64> {
        (0..dim)
            .map(|x| self.terms.iter().map(|(c, p)| c * p.phase(x).re).sum())
            .collect()
    }

    /// Text form.
    pub fn to_text(&self, n: usize) -> String {
        let t: Vec<String> = self
            .terms
            .iter()
            .map(|(c, p)| {
                if *c == 1.0 {
                    p.to_text(n)
                } else {
                    format!("{c}*{}", p.to_text(n))
                }
            })
            .collect();
        t.join(" + ")
    }
}

fn parse_string(body: &str, n: usize) -> Result<PauliString, String> {
    let mut p = PauliString { x: 0, z: 0 };
    let compact = !body.contains(' ')
        && body.chars().count() == n
        && body.chars().all(|c| "IXYZixyz".contains(c));
    if compact {
        for (q, c) in body.chars().enumerate() {
            set(&mut p, c, q)?;
        }
        return Ok(p);
    }
    for f in body.split_whitespace() {
        if f == "I" || f == "i" {
            continue; // the identity factor
        }
        let mut chars = f.chars();
        let letter = chars.next().ok_or("empty factor")?;
        let q: usize = chars
            .as_str()
            .parse()
            .map_err(|_| format!("bad factor `{f}` (expected X<q>, Y<q> or Z<q>, e.g. Z0)"))?;
        if q >= n {
            return Err(format!("qubit {q} out of range for {n} qubits"));
        }
        if (p.x | p.z) >> q & 1 == 1 {
            return Err(format!("qubit {q} appears twice"));
        }
        set(&mut p, letter, q)?;
    }
    Ok(p)
}

fn set(p: &mut PauliString, c: char, q: usize) -> Result<(), String> {
    match c.to_ascii_uppercase() {
        'I' => {}
        'X' => p.x |= 1 << q,
        'Y' => {
            p.x |= 1 << q;
            p.z |= 1 << q
        }
        'Z' => p.z |= 1 << q,
        other => return Err(format!("unknown Pauli `{other}`")),
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_forms_agree() {
        let a = Observable::parse("Z0 Z1 Z2 Z3", 4).unwrap();
        let b = Observable::parse("ZZZZ", 4).unwrap();
        assert_eq!(a, b);
        let c = Observable::parse("0.5*X0 Y1 + Z2", 3).unwrap();
        assert_eq!(c.terms.len(), 2);
        assert_eq!(c.terms[0].1.letter(1), 'Y');
        assert!(Observable::parse("Z5", 4).is_err());
        assert!(Observable::parse("Q0", 4).is_err());
        assert!(Observable::parse("Z0 Z0", 4).is_err());
        let id = Observable::parse("2*I", 3).unwrap();
        assert_eq!(id.terms[0].1, PauliString { x: 0, z: 0 });
        assert_eq!(Observable::parse(&c.to_text(3), 3).unwrap(), c);
    }

    #[test]
    fn pauli_y_on_plus_i_state() {
        // |+i⟩ = (|0⟩ + i|1⟩)/√2 has ⟨Y⟩ = 1, ⟨X⟩ = ⟨Z⟩ = 0.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let psi = [C64::new(h, 0.0), C64::new(0.0, h)];
        let e = |t: &str| Observable::parse(t, 1).unwrap().expectation(&psi);
        assert!((e("Y0") - 1.0).abs() < 1e-15);
        assert!(e("X0").abs() < 1e-15 && e("Z0").abs() < 1e-15);
    }
}
