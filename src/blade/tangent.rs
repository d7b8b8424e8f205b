//! Exact first-order changes of the reduced blade matrices and of the mode shapes when the
//! section stiffness changes (PHYSICS.md §9.1–§9.2): the blade part of the paper's Eq. (5).
//!
//! With the full-DOF stiffness derivative dK (assembled from `∫ Bᵀ dK_sec B`, linear in K_sec),
//! the recovery map R = T₁[I; X] and X = −K_ll⁻¹ K_lm of [`super::assembly`]:
//!
//! ```text
//! dX   = −K_ll⁻¹ T_lᵀ dK R                         (T_l: the shear columns of T₁)
//! dK_r = Rᵀ dK R                                   (derivative of a Schur complement)
//! dM_r = dXᵀ M_lx + M_lxᵀ dX,   M_lx = M_lm + M_ll X
//! dG_r = dXᵀ G_lx − G_lxᵀ dX,   G_lx = G_lm + G_ll X   (G skew)
//! dR   = T_l dX
//! ```
//!
//! Mode shapes (mass-normalized, distinct ω): with λ = ω², dλ = φᵀ(dK_r − λ dM_r)φ, and dφ from
//! the bordered system (an equivalent, non-singular form of Nelson's method, §9.2)
//!
//! ```text
//! [ K_r − λM_r   M_r φ ] [ dφ ]   [ −(dK_r − λ dM_r − dλ M_r) φ ]
//! [ (M_r φ)ᵀ       0   ] [ μ  ] = [ −½ φᵀ dM_r φ                ]
//! ```
//!
//! whose last row is the derivative of φᵀ M_r φ = 1 (μ comes out zero). The sign convention of
//! [`super::modes::modes_of`] (largest full component positive) is locally constant, so these are
//! the derivatives of the shapes the modal model actually uses.

use super::assembly::Assembled;
use super::derivatives::StiffnessDerivative;
use super::element::{elastic_stiffness, gauss_legendre, strain_quadrature, NDOF};
use super::error::BladeError;
use super::model::BladeModel;
use nalgebra::{DMatrix, DVector, Matrix6};

/// First-order changes of the reduced matrices of one [`Assembled`] for one direction dK_sec.
#[derive(Debug, Clone)]
pub struct ReducedTangent {
    pub k: DMatrix<f64>,
    pub m: DMatrix<f64>,
    pub g: DMatrix<f64>,
    /// dR (n_full × n_reduced).
    pub recovery: DMatrix<f64>,
}

impl BladeModel {
    /// The per-element section-stiffness derivatives of `d` (validated: count and finiteness);
    /// `v` names the variable in errors.
    pub fn per_element(
        &self,
        d: &StiffnessDerivative,
        v: usize,
    ) -> Result<Vec<Matrix6<f64>>, BladeError> {
        let ne = self.elements.len();
        let list = match d {
            StiffnessDerivative::Uniform(m) => vec![*m; ne],
            StiffnessDerivative::PerElement(list) => {
                if list.len() != ne {
                    return Err(BladeError::invalid(
                        format!("derivatives/{v}"),
                        format!("expected {ne} element matrices, got {}", list.len()),
                    ));
                }
                list.clone()
            }
        };
        if list.iter().any(|m| m.iter().any(|x| !x.is_finite())) {
            return Err(BladeError::invalid(
                format!("derivatives/{v}"),
                "non-finite entry",
            ));
        }
        Ok(list)
    }

    /// dK of the full (unreduced) stiffness at collective `pitch` for per-element dK_sec.
    pub fn full_stiffness_tangent(&self, pitch: f64, dk_sec: &[Matrix6<f64>]) -> DMatrix<f64> {
        let n = self.n_full();
        let mut dk = DMatrix::zeros(n, n);
        let gauss = gauss_legendre(self.gauss_points);
        for (e, geo) in self.geometries(pitch).iter().enumerate() {
            if dk_sec[e].amax() == 0.0 {
                continue;
            }
            let ke = elastic_stiffness(&dk_sec[e], geo, self.elements[e].props.twist_rate, &gauss);
            for a in 0..NDOF {
                let i = Self::global_dof(e, a);
                for b in 0..NDOF {
                    dk[(i, Self::global_dof(e, b))] += ke[(a, b)];
                }
            }
        }
        dk
    }

    /// dK_r = Rᵀ dK R alone, through the full-DOF dK (the reference for
    /// [`Self::projected_stiffness_tangent`], which the modal model's pitch nodes use).
    pub fn reduced_stiffness_tangent(
        &self,
        assembled: &Assembled,
        dk_sec: &[Matrix6<f64>],
    ) -> DMatrix<f64> {
        let r = &assembled.recovery;
        let k = r.transpose() * (self.full_stiffness_tangent(assembled.pitch, dk_sec) * r);
        (&k + k.transpose()) * 0.5
    }

    /// Φᵀ dK_r Φ of [`Self::reduced_stiffness_tangent`] projected on the modes whose
    /// full-DOF shapes are the columns of `shapes` (Q = R Φ, n_full × m), without forming dK_r:
    ///
    /// ```text
    /// Qᵀ dK Q = Σ_elements Σ_Gauss w L (B Q_e)ᵀ dK_sec (B Q_e)
    /// ```
    ///
    /// with B the strain matrix of `elastic_stiffness` ([`strain_quadrature`]) and Q_e the
    /// element's rows of Q, then
    /// symmetrized as dK_r is. The same quantity as Φᵀ dK_r Φ (to rounding), at a small
    /// fraction of the cost of the full-DOF products: the modal model needs it at every
    /// pitch node for every design direction.
    pub fn projected_stiffness_tangent(
        &self,
        pitch: f64,
        shapes: &DMatrix<f64>,
        dk_sec: &[Matrix6<f64>],
    ) -> DMatrix<f64> {
        let m = shapes.ncols();
        let mut out = DMatrix::zeros(m, m);
        let gauss = gauss_legendre(self.gauss_points);
        let mut q_e = DMatrix::zeros(NDOF, m);
        for (e, geo) in self.geometries(pitch).iter().enumerate() {
            if dk_sec[e].amax() == 0.0 {
                continue;
            }
            for a in 0..NDOF {
                q_e.row_mut(a)
                    .copy_from(&shapes.row(Self::global_dof(e, a)));
            }
            let twist_rate = self.elements[e].props.twist_rate;
            for (dx, b) in strain_quadrature(geo, twist_rate, &gauss) {
                let strains = b * &q_e;
                let weighted = dk_sec[e] * &strains;
                out.gemm_tr(dx, &strains, &weighted, 1.0);
            }
        }
        (&out + out.transpose()) * 0.5
    }

    /// The reduced-matrix tangents of `assembled` for per-element dK_sec (see the module docs).
    pub fn reduced_tangent(
        &self,
        assembled: &Assembled,
        dk_sec: &[Matrix6<f64>],
    ) -> ReducedTangent {
        let dk_full = self.full_stiffness_tangent(assembled.pitch, dk_sec);
        let r = &assembled.recovery;
        let dkr = &dk_full * r;
        let k = r.transpose() * &dkr;
        let cond = &assembled.cond;
        let nm = r.ncols();
        let nl = cond.shear_cols.len();
        let mut rl = DMatrix::zeros(nl, nm);
        for (l, col) in cond.shear_cols.iter().enumerate() {
            for &(i, t) in col {
                for j in 0..nm {
                    rl[(l, j)] += t * dkr[(i, j)];
                }
            }
        }
        let dx = -cond.k_ll.solve(&rl);
        let m = dx.transpose() * &cond.m_lx + cond.m_lx.transpose() * &dx;
        let g = dx.transpose() * &cond.g_lx - cond.g_lx.transpose() * &dx;
        let mut recovery = DMatrix::zeros(r.nrows(), nm);
        for (l, col) in cond.shear_cols.iter().enumerate() {
            for &(i, t) in col {
                for j in 0..nm {
                    recovery[(i, j)] += t * dx[(l, j)];
                }
            }
        }
        ReducedTangent {
            k: (&k + k.transpose()) * 0.5,
            m,
            g,
            recovery,
        }
    }
}

/// dλ and dφ of mass-normalized modes `shapes` (columns, eigenvalues λ = ω² in `omega_sq`) of
/// (K_r, M_r) for the tangent `t`. Returns (dφ as columns, dλ).
pub fn mode_tangents(
    assembled: &Assembled,
    t: &ReducedTangent,
    shapes: &DMatrix<f64>,
    omega_sq: &[f64],
) -> Result<(DMatrix<f64>, Vec<f64>), BladeError> {
    let n = assembled.k.nrows();
    let (k, m) = (&assembled.k, &assembled.m);
    let mut dphi = DMatrix::zeros(n, shapes.ncols());
    let mut dlam = Vec::with_capacity(shapes.ncols());
    for (j, &lam) in omega_sq.iter().enumerate() {
        let phi = shapes.column(j).into_owned();
        let m_phi = m * &phi;
        let dm_phi = &t.m * &phi;
        let dk_phi = &t.k * &phi;
        let dl = phi.dot(&dk_phi) - lam * phi.dot(&dm_phi);
        let mut b = DMatrix::zeros(n + 1, n + 1);
        b.view_mut((0, 0), (n, n)).copy_from(&(k - m * lam));
        b.view_mut((0, n), (n, 1)).copy_from(&m_phi);
        b.view_mut((n, 0), (1, n)).copy_from(&m_phi.transpose());
        let mut rhs = DVector::zeros(n + 1);
        rhs.rows_mut(0, n)
            .copy_from(&(-(dk_phi - dm_phi * lam - &m_phi * dl)));
        rhs[n] = -0.5 * phi.dot(&(&t.m * &phi));
        let sol = b
            .lu()
            .solve(&rhs)
            .ok_or(BladeError::RepeatedEigenvalue { index: j })?;
        dphi.column_mut(j).copy_from(&sol.rows(0, n));
        dlam.push(dl);
    }
    Ok((dphi, dlam))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::blade::element::SectionProps;
    use crate::blade::modes::modes_of;
    use nalgebra::Vector6;

    /// A coupled, twisted blade so that every tangent term (shear condensation, root slaves,
    /// Coriolis) is exercised.
    fn blade(scale: f64) -> BladeModel {
        let mut k = Matrix6::from_diagonal(&Vector6::new(
            377.2, 50.33, 25.77, 3.791e-3, 8.075e-3, 2.225e-2,
        ));
        k[(3, 4)] = -1.2e-3 * scale;
        k[(4, 3)] = k[(3, 4)];
        k[(3, 5)] = 4e-4;
        k[(5, 3)] = 4e-4;
        k[(3, 3)] *= scale;
        let props = SectionProps {
            stiffness: k,
            mass: 1.0,
            cg_offset: 0.0,
            km1: 0.005,
            km2: 0.02,
            twist_rate: -0.14,
        };
        BladeModel::uniform(4, 0.05, props).unwrap()
    }

    fn direction() -> Matrix6<f64> {
        // d/d(scale) of the matrix above.
        let mut d = Matrix6::zeros();
        d[(3, 4)] = -1.2e-3;
        d[(4, 3)] = -1.2e-3;
        d[(3, 3)] = 3.791e-3;
        d
    }

    /// Reduced tangents and mode-shape tangents against central differences of the assembly and
    /// the eigen-solution (step 1e-5 in the scale; O(h²) truncation ≈ 1e-10, tolerance 1e-6
    /// relative to the largest entry).
    #[test]
    fn tangents_match_central_differences() {
        let b0 = blade(1.0);
        let pitch = 0.12;
        let a0 = b0.assemble(pitch, 1.0).unwrap();
        let d = vec![direction(); 4];
        let t = b0.reduced_tangent(&a0, &d);
        let h = 1e-5;
        let ap = blade(1.0 + h).assemble(pitch, 1.0).unwrap();
        let am = blade(1.0 - h).assemble(pitch, 1.0).unwrap();
        let check = |name: &str, exact: &DMatrix<f64>, p: &DMatrix<f64>, m: &DMatrix<f64>| {
            let fd = (p - m) / (2.0 * h);
            let scale = exact.amax().max(fd.amax());
            let err = (exact - &fd).amax();
            assert!(err <= 1e-6 * scale, "{name}: err {err:e} of {scale:e}");
        };
        check("K", &t.k, &ap.k, &am.k);
        check("M", &t.m, &ap.m, &am.m);
        check("G", &t.g, &ap.g, &am.g);
        check("R", &t.recovery, &ap.recovery, &am.recovery);
        assert!(
            t.m.amax() > 0.0 && t.recovery.amax() > 0.0,
            "tangents are live"
        );

        let n = 6;
        let m0 = modes_of(&a0, n).unwrap();
        let lam: Vec<f64> = m0.frequencies.iter().map(|w| w * w).collect();
        let (dphi, dlam) = mode_tangents(&a0, &t, &m0.shapes, &lam).unwrap();
        let mp = modes_of(&ap, n).unwrap();
        let mm = modes_of(&am, n).unwrap();
        for j in 0..n {
            let fd_l = (mp.frequencies[j].powi(2) - mm.frequencies[j].powi(2)) / (2.0 * h);
            assert!(
                (dlam[j] - fd_l).abs() <= 1e-6 * lam[j],
                "dλ_{j}: {} vs {fd_l}",
                dlam[j]
            );
            let fd = (mp.shapes.column(j) - mm.shapes.column(j)) / (2.0 * h);
            let err = (dphi.column(j) - &fd).amax();
            assert!(
                err <= 1e-5 * m0.shapes.column(j).amax(),
                "dφ_{j}: err {err:e}"
            );
        }
    }

    /// The element-by-element projection equals Φᵀ dK_r Φ formed through the full-DOF dK_r
    /// (an identity: Qᵀ dK Q with Q = RΦ and dK_r = Rᵀ dK R), to rounding: 1e-12 of the largest
    /// entry. At a pitch node away from the basis pitch, with one element's tangent zero so
    /// that the skipped elements are covered too.
    #[test]
    fn projected_stiffness_tangent_equals_the_full_dof_product() {
        let b0 = blade(1.0);
        let pitch = 0.31;
        let a = b0.assemble(pitch, 1.0).unwrap();
        let phi = modes_of(&b0.assemble(0.12, 1.0).unwrap(), 6)
            .unwrap()
            .shapes;
        let mut d = vec![direction(); 4];
        d[2] = Matrix6::zeros();
        let full = phi.transpose() * b0.reduced_stiffness_tangent(&a, &d) * &phi;
        let projected = b0.projected_stiffness_tangent(a.pitch, &(&a.recovery * &phi), &d);
        let err = (&projected - &full).amax();
        assert!(full.amax() > 0.0, "the tangent is live");
        assert!(
            err <= 1e-12 * full.amax(),
            "err {err:e} of {:e}",
            full.amax()
        );
    }
}
