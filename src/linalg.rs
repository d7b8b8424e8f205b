//! Dense LU factorization for the large linear solves (the FET Newton Jacobian, 4N_t·n unknowns),
//! by faer's blocked, vectorized partial-pivoting LU; nalgebra stays the matrix type at the API.
//!
//! faer runs sequentially here ([`sequential`]): the matrices are a few hundred rows, where
//! rayon's thread hand-offs cost more than they save (a quarter of a trimmed analysis went to
//! futex waits when it was left parallel). Parallelism is coarse instead: across jobs in the
//! service, and across the independent Floquet stage matrices of one analysis
//! ([`crate::analysis::LinearizedRotor`]), a few milliseconds of work per hand-off.

use faer::linalg::solvers::Solve;
use faer::{MatMut, MatRef};
use nalgebra::{DMatrix, DVector};

/// Make faer's global parallelism sequential (idempotent; one relaxed atomic store).
pub fn sequential() {
    faer::set_global_parallelism(faer::Par::Seq);
}

/// A factorized square matrix.
pub struct DenseLu {
    lu: faer::linalg::solvers::PartialPivLu<f64>,
    n: usize,
}

impl DenseLu {
    /// Factorize `a` (square). `None` if it has a non-finite entry.
    pub fn new(a: &DMatrix<f64>) -> Option<Self> {
        sequential();
        let n = a.nrows();
        if a.ncols() != n || a.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let view = MatRef::from_column_major_slice(a.as_slice(), n, n);
        Some(Self {
            lu: view.partial_piv_lu(),
            n,
        })
    }

    /// x with A x = b; `None` if the solution is not finite (A singular).
    pub fn solve(&self, b: &DVector<f64>) -> Option<DVector<f64>> {
        let mut x = b.clone();
        if x.len() != self.n {
            return None;
        }
        self.lu.solve_in_place(MatMut::from_column_major_slice_mut(
            x.as_mut_slice(),
            self.n,
            1,
        ));
        x.iter().all(|v| v.is_finite()).then_some(x)
    }

    /// X with A X = B for several right-hand sides (columns of `b`); `None` if not finite.
    pub fn solve_matrix(&self, b: &DMatrix<f64>) -> Option<DMatrix<f64>> {
        if b.nrows() != self.n {
            return None;
        }
        let mut x = b.clone();
        let cols = x.ncols();
        self.lu.solve_in_place(MatMut::from_column_major_slice_mut(
            x.as_mut_slice(),
            self.n,
            cols,
        ));
        x.iter().all(|v| v.is_finite()).then_some(x)
    }

    /// The dimension.
    pub fn dim(&self) -> usize {
        self.n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Solves against a known solution of a non-symmetric system needing pivoting
    /// (a₀₀ = 0), tolerance 1e-12; a singular matrix gives `None`.
    #[test]
    fn solves_with_pivoting_and_flags_singular() {
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0]);
        let x = DVector::from_column_slice(&[1.0, -2.0, 0.5]);
        let b = &a * &x;
        let lu = DenseLu::new(&a).unwrap();
        assert!((lu.solve(&b).unwrap() - x).amax() < 1e-12);
        let s = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        let lu = DenseLu::new(&s).unwrap();
        assert!(lu.solve(&DVector::from_column_slice(&[1.0, 1.0])).is_none());
    }
}
