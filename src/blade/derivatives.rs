//! Exact frequency derivatives with respect to the section stiffness (PHYSICS.md §9.2).
//!
//! For `K_r φ = ω² M_r φ` with `φᵀ M_r φ = 1`: `d(ω²) = φᵀ (dK_r − ω² dM_r) φ`, `dω = d(ω²)/(2ω)`.
//! The element stiffness is linear in K_sec, so dK_full is assembled from `∫ Bᵀ dK_sec B`, and
//! with `q = R φ` (the full shape) `φᵀ dK_r φ = qᵀ dK_full q` (the derivative of a Schur
//! complement is the congruence by the recovery map). The reduced mass depends on K through the
//! Guyan recovery of the two root shear DOFs (§3.5): `M_r = M_mm + M_ml X + Xᵀ M_lm + Xᵀ M_ll X`,
//! `X = −K_ll⁻¹ K_lm`, hence `φᵀ dM_r φ = 2 (M_lx φ)·(dX φ)` with `dX φ = −K_ll⁻¹ (T₁ᵀ dK_full q)_l`.
//! Kept exact so that the derivative matches finite differences to round-off.

use super::assembly::Assembled;
use super::element::{elastic_stiffness, gauss_legendre, NDOF};
use super::error::BladeError;
use super::model::BladeModel;
use super::modes::{modes_of, ModeSettings, Modes};
use nalgebra::{DMatrix, DVector, Matrix6};

/// A derivative of the nondimensional section stiffness with respect to one design variable.
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)] // Uniform is the common case; boxing it buys nothing here
pub enum StiffnessDerivative {
    /// The same dK_sec in every element.
    Uniform(Matrix6<f64>),
    /// One dK_sec per element (root to tip).
    PerElement(Vec<Matrix6<f64>>),
}

/// Modes and their frequency derivatives.
#[derive(Debug, Clone)]
pub struct FrequencyDerivatives {
    pub modes: Modes,
    /// dω_k/dD_j (per rev per unit of the variable): n_modes × n_variables.
    pub d_frequency: DMatrix<f64>,
}

impl BladeModel {
    /// Modes at `settings` and dω/dD for each stiffness derivative in `derivs`.
    pub fn frequency_derivatives(
        &self,
        settings: &ModeSettings,
        derivs: &[StiffnessDerivative],
    ) -> Result<FrequencyDerivatives, BladeError> {
        let a = self.assemble(settings.pitch, settings.omega_ratio)?;
        let modes = modes_of(&a, settings.n_modes)?;
        let d = self.frequency_derivatives_of(&a, &modes, derivs)?;
        Ok(FrequencyDerivatives {
            modes,
            d_frequency: d,
        })
    }

    /// dω/dD for modes already computed from `assembled` (n_modes × n_variables).
    pub fn frequency_derivatives_of(
        &self,
        assembled: &Assembled,
        modes: &Modes,
        derivs: &[StiffnessDerivative],
    ) -> Result<DMatrix<f64>, BladeError> {
        let ne = self.elements.len();
        let nmodes = modes.frequencies.len();
        let gauss = gauss_legendre(self.gauss_points);
        let geos = self.geometries(assembled.pitch);
        let full_shapes: Vec<DVector<f64>> = (0..nmodes)
            .map(|j| &assembled.recovery * modes.shapes.column(j))
            .collect();
        let mlx_phi: Vec<DVector<f64>> = (0..nmodes)
            .map(|j| &assembled.cond.m_lx * modes.shapes.column(j))
            .collect();
        let mut out = DMatrix::zeros(nmodes, derivs.len());
        for (v, d) in derivs.iter().enumerate() {
            let dk_sec = self.per_element(d, v)?;
            let dke: Vec<Option<_>> = (0..ne)
                .map(|e| {
                    (dk_sec[e].amax() > 0.0).then(|| {
                        elastic_stiffness(
                            &dk_sec[e],
                            &geos[e],
                            self.elements[e].props.twist_rate,
                            &gauss,
                        )
                    })
                })
                .collect();
            for (j, q) in full_shapes.iter().enumerate() {
                let mut s = DVector::<f64>::zeros(q.len());
                let mut quad = 0.0;
                for (e, dk) in dke.iter().enumerate() {
                    let Some(dk) = dk else { continue };
                    let map: Vec<usize> = (0..NDOF).map(|a| Self::global_dof(e, a)).collect();
                    let qe = nalgebra::SVector::<f64, NDOF>::from_fn(|a, _| q[map[a]]);
                    let se = dk * qe;
                    quad += qe.dot(&se);
                    for a in 0..NDOF {
                        s[map[a]] += se[a];
                    }
                }
                let r_l = DVector::from_iterator(
                    assembled.cond.shear_cols.len(),
                    assembled
                        .cond
                        .shear_cols
                        .iter()
                        .map(|col| col.iter().map(|&(i, t)| t * s[i]).sum::<f64>()),
                );
                let dx_phi = -assembled.cond.k_ll.solve(&r_l);
                let dm = 2.0 * mlx_phi[j].dot(&dx_phi);
                let w = modes.frequencies[j];
                out[(j, v)] = (quad - w * w * dm) / (2.0 * w);
            }
        }
        Ok(out)
    }
}
