//! The observables' Pauli supports, listed once per circuit for the product-state kernel
//! (`product.rs`). On a product state a term's expectation is the product of one Bloch
//! component per qubit of its support, so the kernel walks the supports instead of testing
//! every qubit of every term for every sample (and, in the adjoint sweep, for every block).

use crate::quantum::observable::Observable;

/// One Pauli term of an observable.
#[derive(Clone, Debug)]
pub(crate) struct Term {
    pub(crate) coef: f64,
    /// `(qubit, letter)` for every non-identity factor, in ascending qubit order.
    pub(crate) support: Vec<(usize, usize)>,
}

impl Term {
    /// The product of the support's Bloch components, leaving out qubit `skip`, in
    /// ascending qubit order.
    #[inline]
    pub(crate) fn product(&self, bloch: &[[f64; 3]], skip: usize) -> f64 {
        self.support
            .iter()
            .filter(|&&(q, _)| q != skip)
            .map(|&(q, a)| bloch[q][a])
            .product()
    }
}

/// Every observable's terms by support, and for each qubit the terms that act on it.
#[derive(Clone, Debug)]
pub(crate) struct ProductTerms {
    /// Per observable, its terms in their order.
    pub(crate) by_obs: Vec<Vec<Term>>,
    /// Per qubit, `(observable, term, letter)` for every term with a letter on it, in
    /// (observable, term) order.
    pub(crate) by_qubit: Vec<Vec<(usize, usize, usize)>>,
}

impl ProductTerms {
    pub(crate) fn new(observables: &[Observable], n: usize) -> Self {
        let by_obs: Vec<Vec<Term>> = observables
            .iter()
            .map(|o| {
                o.terms
                    .iter()
                    .map(|(coef, ps)| Term {
                        coef: *coef,
                        // Letters as Bloch-vector indices: X = 0, Y = 1, Z = 2.
                        support: (0..n)
                            .filter_map(|q| "XYZ".find(ps.letter(q)).map(|a| (q, a)))
                            .collect(),
                    })
                    .collect()
            })
            .collect();
        let mut by_qubit = vec![Vec::new(); n];
        for (k, terms) in by_obs.iter().enumerate() {
            for (t, term) in terms.iter().enumerate() {
                for &(q, a) in &term.support {
                    by_qubit[q].push((k, t, a));
                }
            }
        }
        Self { by_obs, by_qubit }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn supports_and_per_qubit_lists() {
        let obs = [
            Observable::parse("0.5*X0 Z2 + Y1", 3).unwrap(),
            Observable::parse("Z1", 3).unwrap(),
        ];
        let t = ProductTerms::new(&obs, 3);
        assert_eq!(t.by_obs[0][0].support, vec![(0, 0), (2, 2)]);
        assert_eq!(t.by_obs[0][0].coef, 0.5);
        assert_eq!(t.by_obs[0][1].support, vec![(1, 1)]);
        assert_eq!(t.by_qubit[1], vec![(0, 1, 1), (1, 0, 2)]);
        assert_eq!(t.by_qubit[2], vec![(0, 0, 2)]);
        let bloch = [[2.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 3.0]];
        assert_eq!(t.by_obs[0][0].product(&bloch, usize::MAX), 6.0);
        assert_eq!(t.by_obs[0][0].product(&bloch, 2), 2.0);
    }
}
