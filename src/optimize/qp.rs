//! Dense convex quadratic programs, solved by Clarabel's interior-point method:
//!
//! ```text
//!     minimize ½ zᵀ H z + cᵀ z    subject to   A z ≤ b
//! ```
//!
//! with H symmetric positive semidefinite. The SQP method ([`super::sqp`]) poses its
//! trust-region subproblem in this form; its sizes are tiny (a few variables, a few tens of
//! rows), so the matrices are converted to Clarabel's sparse form whole.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use nalgebra::{DMatrix, DVector};

/// A solved QP: the minimizer and the multipliers of the rows of A (≥ 0).
#[derive(Debug, Clone)]
pub struct QpSolution {
    pub z: DVector<f64>,
    pub multipliers: DVector<f64>,
    /// Whether Clarabel reported full accuracy (otherwise its reduced-accuracy solution).
    pub accurate: bool,
}

/// Why a QP could not be solved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QpError {
    #[error("the QP has inconsistent sizes: {0}")]
    Dimensions(String),
    #[error("the QP solver stopped with status {0}")]
    Solver(String),
}

fn csc_upper(h: &DMatrix<f64>) -> CscMatrix<f64> {
    let n = h.ncols();
    let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
    for j in 0..n {
        for i in 0..=j {
            let v = 0.5 * (h[(i, j)] + h[(j, i)]);
            if v != 0.0 {
                rows.push(i);
                cols.push(j);
                vals.push(v);
            }
        }
    }
    CscMatrix::new_from_triplets(n, n, rows, cols, vals)
}

fn csc(a: &DMatrix<f64>) -> CscMatrix<f64> {
    let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            let v = a[(i, j)];
            if v != 0.0 {
                rows.push(i);
                cols.push(j);
                vals.push(v);
            }
        }
    }
    CscMatrix::new_from_triplets(a.nrows(), a.ncols(), rows, cols, vals)
}

/// Solve min ½zᵀHz + cᵀz subject to A z ≤ b.
pub fn solve(
    h: &DMatrix<f64>,
    c: &DVector<f64>,
    a: &DMatrix<f64>,
    b: &DVector<f64>,
) -> Result<QpSolution, QpError> {
    let n = c.len();
    if h.nrows() != n || h.ncols() != n || a.ncols() != n || a.nrows() != b.len() {
        return Err(QpError::Dimensions(format!(
            "H {}×{}, c {n}, A {}×{}, b {}",
            h.nrows(),
            h.ncols(),
            a.nrows(),
            a.ncols(),
            b.len()
        )));
    }
    let p = csc_upper(h);
    let q: Vec<f64> = c.iter().copied().collect();
    let am = csc(a);
    let bv: Vec<f64> = b.iter().copied().collect();
    let cones = [NonnegativeConeT(b.len())];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .tol_gap_abs(1e-12)
        .tol_gap_rel(1e-12)
        .tol_feas(1e-12)
        .build()
        .map_err(|e| QpError::Solver(format!("settings: {e}")))?;
    let mut solver = DefaultSolver::new(&p, &q, &am, &bv, &cones, settings)
        .map_err(|e| QpError::Solver(format!("setup: {e:?}")))?;
    solver.solve();
    let status = solver.solution.status;
    let accurate = matches!(status, SolverStatus::Solved);
    if !(accurate || matches!(status, SolverStatus::AlmostSolved)) {
        return Err(QpError::Solver(format!("{status:?}")));
    }
    let z = DVector::from_vec(solver.solution.x.clone());
    let multipliers = DVector::from_iterator(b.len(), solver.solution.z.iter().map(|v| v.max(0.0)));
    if z.iter().any(|v| !v.is_finite()) {
        return Err(QpError::Solver("non-finite solution".into()));
    }
    Ok(QpSolution {
        z,
        multipliers,
        accurate,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Clarabel's own QP example (examples/rust/example_qp.rs) with the equality written as two
    /// inequalities: min 3x² + 2y² − x − 4y s.t. x = 2y, |x|, |y| ≤ 1. Closed form on the line
    /// x = 2y: 12y² + 2y² − 2y − 4y → y = 3/14, x = 3/7.
    #[test]
    fn clarabel_solves_a_small_qp() {
        let h = DMatrix::from_row_slice(2, 2, &[6.0, 0.0, 0.0, 4.0]);
        let c = DVector::from_vec(vec![-1.0, -4.0]);
        let a = DMatrix::from_row_slice(
            6,
            2,
            &[
                1.0, -2.0, -1.0, 2.0, 1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, -1.0,
            ],
        );
        let b = DVector::from_vec(vec![0.0, 0.0, 1.0, 1.0, 1.0, 1.0]);
        let s = solve(&h, &c, &a, &b).unwrap();
        assert!((s.z[0] - 3.0 / 7.0).abs() < 1e-8, "{}", s.z);
        assert!((s.z[1] - 3.0 / 14.0).abs() < 1e-8, "{}", s.z);
        // Stationarity: H z + c + Aᵀ λ = 0.
        let r = &h * &s.z + &c + a.transpose() * &s.multipliers;
        assert!(r.amax() < 1e-7, "{r}");
    }

    #[test]
    fn an_infeasible_qp_is_an_error() {
        let h = DMatrix::identity(1, 1);
        let c = DVector::zeros(1);
        let a = DMatrix::from_row_slice(2, 1, &[1.0, -1.0]);
        let b = DVector::from_vec(vec![-1.0, -1.0]);
        assert!(solve(&h, &c, &a, &b).is_err());
    }
}
