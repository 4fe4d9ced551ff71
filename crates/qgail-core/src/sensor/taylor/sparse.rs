//! Compressed-row patterns of the Taylor kernel's real superoperators: the union of several
//! matrices' nonzeros, the values of a matrix on it, and the transposed pattern.

use nalgebra::DMatrix;

/// A sparse matrix in compressed rows, with the row of every entry.
#[derive(Clone, Debug, Default)]
pub(super) struct Csr {
    pub start: Vec<usize>,
    pub row: Vec<usize>,
    pub col: Vec<usize>,
}

impl Csr {
    /// The union of the nonzero patterns of `mats` (all n×n).
    pub fn union(n: usize, mats: &[&DMatrix<f64>]) -> Self {
        let mut s = Csr {
            start: vec![0],
            ..Default::default()
        };
        for i in 0..n {
            for j in 0..n {
                if mats.iter().any(|m| m[(i, j)] != 0.0) {
                    s.row.push(i);
                    s.col.push(j);
                }
            }
            s.start.push(s.col.len());
        }
        s
    }

    /// The transposed pattern, and for each of its entries the index of the same entry here.
    pub fn transpose(&self) -> (Self, Vec<usize>) {
        let mut order: Vec<usize> = (0..self.col.len()).collect();
        order.sort_by_key(|&e| (self.col[e], self.row[e]));
        let n = self.start.len() - 1;
        let mut t = Csr {
            start: vec![0; n + 1],
            row: order.iter().map(|&e| self.col[e]).collect(),
            col: order.iter().map(|&e| self.row[e]).collect(),
        };
        for &r in &t.row {
            t.start[r + 1] += 1;
        }
        for i in 0..n {
            t.start[i + 1] += t.start[i];
        }
        (t, order)
    }

    /// Values of `m` on the pattern (entries outside it must be zero).
    pub fn values(&self, m: &DMatrix<f64>) -> Vec<f64> {
        self.row
            .iter()
            .zip(&self.col)
            .map(|(&i, &j)| m[(i, j)])
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn union_values_and_transpose() {
        let a = DMatrix::from_row_slice(3, 3, &[1.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 3.0, 0.0]);
        let b = DMatrix::from_row_slice(3, 3, &[0.0, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 0.0, 5.0]);
        let p = Csr::union(3, &[&a, &b]);
        assert_eq!(p.start, [0, 2, 3, 5]);
        assert_eq!(
            (p.row.clone(), p.col.clone()),
            (vec![0, 0, 1, 2, 2], vec![0, 2, 0, 1, 2])
        );
        assert_eq!(p.values(&a), [1.0, 2.0, 0.0, 3.0, 0.0]);
        let (t, perm) = p.transpose();
        let at = a.transpose();
        let va = p.values(&a);
        let vt: Vec<f64> = perm.iter().map(|&e| va[e]).collect();
        assert_eq!(vt, t.values(&at));
        assert_eq!(t.start, [0, 2, 3, 5]);
        for (e, (&i, &j)) in t.row.iter().zip(&t.col).enumerate() {
            assert_eq!((p.row[perm[e]], p.col[perm[e]]), (j, i));
        }
    }
}
