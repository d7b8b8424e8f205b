//! Factorization of the FET Newton Jacobian by static condensation of the element-interior
//! nodes (PHYSICS.md §5.4).
//!
//! The quartic time elements share only their end nodes, so the Jacobian J (4N_t·n square) has
//! the structure of a ring of elements: the three interior nodes of element e couple only to the
//! nodes of e, and the end node between e−1 and e only to those two elements. With I_e the
//! interior unknowns of e (3n) and E the end-node unknowns (N_t·n):
//!
//! ```text
//! X_e = J_{I_e I_e}⁻¹ J_{I_e E}                         (3n × n_E, nonzero on e's two end nodes)
//! S   = J_EE − Σ_e J_{E I_e} X_e                        (cyclic block-tridiagonal, N_t·n square)
//! solve J x = b:  y_e = J_{I_e I_e}⁻¹ b_{I_e},  S x_E = b_E − Σ_e J_{E I_e} y_e,
//!                 x_{I_e} = y_e − X_e x_E
//! ```
//!
//! This is the Schur complement of the interior blocks, exact in exact arithmetic; it costs
//! N_t small (3n) factorizations and one N_t·n dense one instead of a 4N_t·n dense LU
//! (at N_t = 12, n = 8: 12 × 24² + 96³ against 384³, about 40× fewer operations). Pivoting
//! happens inside each block; a block that cannot be factored (non-finite) makes [`FetFactor::new`]
//! return `None` and the caller falls back to the dense LU of the whole matrix.

use crate::linalg::DenseLu;
use nalgebra::{DMatrix, DVector};

/// One element's condensation data.
struct ElementBlock {
    /// Global unknown indices of the element's interior nodes (3n).
    interior: Vec<usize>,
    /// End-node indices (into the end-node numbering 0..N_t) the element touches (1 or 2).
    ends: Vec<usize>,
    /// LU of J_{I_e I_e}.
    lu: DenseLu,
    /// X_e = J_{I_e I_e}⁻¹ J_{I_e E_e} (3n × |ends|·n).
    x: DMatrix<f64>,
    /// J_{E_e I_e} (|ends|·n × 3n).
    coupling: DMatrix<f64>,
}

/// A factorized FET Jacobian (condensed or, as a fallback, dense).
pub struct FetFactor(Repr);

enum Repr {
    Condensed {
        n: usize,
        time_elements: usize,
        elements: Vec<ElementBlock>,
        schur: DenseLu,
    },
    Dense(DenseLu),
}

impl std::fmt::Debug for FetFactor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.0 {
            Repr::Condensed {
                n, time_elements, ..
            } => write!(f, "FetFactor::Condensed(n = {n}, N_t = {time_elements})"),
            Repr::Dense(lu) => write!(f, "FetFactor::Dense({})", lu.dim()),
        }
    }
}

/// Global unknown indices of node `g` (node-major ordering, n coordinates per node).
fn node_indices(g: usize, n: usize) -> impl Iterator<Item = usize> {
    (g * n)..(g * n + n)
}

fn gather(j: &DMatrix<f64>, rows: &[usize], cols: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), cols.len(), |r, c| j[(rows[r], cols[c])])
}

impl FetFactor {
    /// Factorize the Jacobian `j` of a FET with `time_elements` quartic elements and `n`
    /// coordinates per node. `None` only if `j` has non-finite entries or a wrong size.
    pub fn new(j: &DMatrix<f64>, n: usize, time_elements: usize) -> Option<Self> {
        let size = 4 * time_elements * n;
        if j.shape() != (size, size) || n == 0 {
            return None;
        }
        Self::condensed(j, n, time_elements)
            .map(FetFactor)
            .or_else(|| DenseLu::new(j).map(|lu| FetFactor(Repr::Dense(lu))))
    }

    fn condensed(j: &DMatrix<f64>, n: usize, nt: usize) -> Option<Repr> {
        let n_end = nt * n;
        let end_global: Vec<usize> = (0..nt).flat_map(|e| node_indices(4 * e, n)).collect();
        let mut schur = gather(j, &end_global, &end_global);
        let mut elements = Vec::with_capacity(nt);
        for e in 0..nt {
            let interior: Vec<usize> = (1..4).flat_map(|k| node_indices(4 * e + k, n)).collect();
            let mut ends = vec![e];
            if (e + 1) % nt != e {
                ends.push((e + 1) % nt);
            }
            let end_cols: Vec<usize> = ends.iter().flat_map(|&k| node_indices(4 * k, n)).collect();
            let lu = DenseLu::new(&gather(j, &interior, &interior))?;
            let x = lu.solve_matrix(&gather(j, &interior, &end_cols))?;
            let coupling = gather(j, &end_cols, &interior);
            let update = &coupling * &x;
            for (a, &ka) in ends.iter().enumerate() {
                for (b, &kb) in ends.iter().enumerate() {
                    let blk = update.view((a * n, b * n), (n, n));
                    let mut target = schur.view_mut((ka * n, kb * n), (n, n));
                    target -= blk;
                }
            }
            elements.push(ElementBlock {
                interior,
                ends,
                lu,
                x,
                coupling,
            });
        }
        debug_assert_eq!(schur.nrows(), n_end);
        let schur = DenseLu::new(&schur)?;
        Some(Repr::Condensed {
            n,
            time_elements: nt,
            elements,
            schur,
        })
    }

    /// x with J x = b; `None` if the solution is not finite (J singular).
    pub fn solve(&self, b: &DVector<f64>) -> Option<DVector<f64>> {
        match &self.0 {
            Repr::Dense(lu) => lu.solve(b),
            Repr::Condensed {
                n,
                time_elements,
                elements,
                schur,
            } => {
                let n = *n;
                if b.len() != 4 * time_elements * n {
                    return None;
                }
                let mut rhs_end =
                    DVector::from_fn(time_elements * n, |i, _| b[(i / n) * 4 * n + i % n]);
                let mut y = Vec::with_capacity(elements.len());
                for el in elements {
                    let bi = DVector::from_fn(el.interior.len(), |r, _| b[el.interior[r]]);
                    let ye = el.lu.solve(&bi)?;
                    let c = &el.coupling * &ye;
                    for (a, &ka) in el.ends.iter().enumerate() {
                        let mut t = rhs_end.rows_mut(ka * n, n);
                        t -= c.rows(a * n, n);
                    }
                    y.push(ye);
                }
                let x_end = schur.solve(&rhs_end)?;
                let mut out = DVector::zeros(b.len());
                for e in 0..*time_elements {
                    out.rows_mut(4 * e * n, n).copy_from(&x_end.rows(e * n, n));
                }
                for (el, ye) in elements.iter().zip(y) {
                    let xe = DVector::from_fn(el.ends.len() * n, |r, _| {
                        x_end[el.ends[r / n] * n + r % n]
                    });
                    let xi = ye - &el.x * xe;
                    for (r, &g) in el.interior.iter().enumerate() {
                        out[g] = xi[r];
                    }
                }
                out.iter().all(|v| v.is_finite()).then_some(out)
            }
        }
    }

    /// Whether the condensed factorization is in use (false: the dense fallback).
    pub fn is_condensed(&self) -> bool {
        matches!(self.0, Repr::Condensed { .. })
    }

    /// X with J X = B, column by column.
    pub fn solve_matrix(&self, b: &DMatrix<f64>) -> Option<DMatrix<f64>> {
        let mut out = DMatrix::zeros(b.nrows(), b.ncols());
        for c in 0..b.ncols() {
            let x = self.solve(&b.column(c).into_owned())?;
            out.set_column(c, &x);
        }
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A random matrix with the FET ring sparsity (each element's 5 nodes fully coupled, the
    /// end node shared with the neighbour, the last node wrapping to node 0) made diagonally
    /// dominant: the condensed solve must match the dense LU solve to round-off (1e-12),
    /// for N_t = 1 (both ends are node 0), 2 and 5.
    #[test]
    fn condensed_solve_matches_dense() {
        let n = 3;
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        for nt in [1usize, 2, 5] {
            let size = 4 * nt * n;
            let mut j = DMatrix::zeros(size, size);
            for e in 0..nt {
                for a in 0..5 {
                    for b in 0..5 {
                        let ga = (4 * e + a) % (4 * nt);
                        let gb = (4 * e + b) % (4 * nt);
                        for r in 0..n {
                            for c in 0..n {
                                j[(ga * n + r, gb * n + c)] += rnd();
                            }
                        }
                    }
                }
            }
            for i in 0..size {
                j[(i, i)] += 10.0;
            }
            let b = DVector::from_fn(size, |i, _| (i as f64 * 0.37).sin());
            let dense = DenseLu::new(&j).unwrap().solve(&b).unwrap();
            let f = FetFactor::new(&j, n, nt).unwrap();
            assert!(f.is_condensed(), "N_t = {nt}");
            let x = f.solve(&b).unwrap();
            assert!((&x - &dense).amax() < 1e-12, "N_t = {nt}");
            assert!((&j * &x - &b).amax() < 1e-11, "N_t = {nt}");
        }
    }
}
