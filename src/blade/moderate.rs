//! What the moderate-deflection terms of the response (PHYSICS.md §3.7, §3.3 Option A) need from
//! the finite-element blade: the linear generalized strains that do not depend on the section
//! pitch, and the foreshortening integrals of the slopes.
//!
//! ```text
//! e(x; θ) = E₀ q + [0, 0, 0, 0, w″cosθ − v″sinθ, v″cosθ + w″sinθ]ᵀ          (§3.2)
//! E₀ q    = [u′, γ_η, γ_ζ, φ′, −γ_ζ′ − θ_tw γ_η, −γ_η′ + θ_tw γ_ζ]ᵀ
//! A(x)    = ∫_e^x (v′ᵀv′ + w′ᵀw′) dξ,     u_fs(x) = −½ qᵀ A(x) q              (§3.3)
//! ```
//!
//! The pitch-dependent curvature part is left to the response, which evaluates it at the
//! azimuth's pitch from the v″, w″ field rows; E₀ carries the shear strains that the modal
//! basis recovers from the condensed shear DOFs (at the basis pitch).

use super::element::{field_rows, gauss_legendre, NDOF};
use super::BladeModel;
use nalgebra::DMatrix;

/// Gauss points per element for A(x): the slopes of the cubic Hermite bending fields are
/// quadratic, their products quartic, so three points integrate them exactly.
const SLOPE_GAUSS_POINTS: usize = 3;

impl BladeModel {
    /// E₀ at radius x for each column of `q_full` (full-DOF vectors): 6 × ncols, the strains of
    /// §0.4 with the pitch-dependent curvature parts of e5 and e6 left out (module docs). The
    /// twist rate is the element's built-in θ_tw; the second-order φ′γ parts of θ₁′γ are
    /// dropped (§3.7 allows it). Zero outside [e, 1].
    pub fn pitch_free_strains_of(&self, q_full: &DMatrix<f64>, x: f64) -> DMatrix<f64> {
        let nc = q_full.ncols();
        let mut out = DMatrix::zeros(6, nc);
        let Some((e, xi)) = self.locate(x) else {
            return out;
        };
        let el = &self.elements[e];
        let f = field_rows(xi, el.length);
        let tw = el.props.twist_rate;
        let rows = [
            f.u_x,
            f.geta,
            f.gzeta,
            f.phi_x,
            -f.gzeta_x - f.geta * tw,
            -f.geta_x + f.gzeta * tw,
        ];
        for a in 0..NDOF {
            let qrow = q_full.row(Self::global_dof(e, a));
            for (r, n) in rows.iter().enumerate() {
                let c = n[a];
                if c != 0.0 {
                    for j in 0..nc {
                        out[(r, j)] += c * qrow[j];
                    }
                }
            }
        }
        out
    }

    /// ∫_e^x (a_v′ᵀ b_v′ + a_w′ᵀ b_w′) dξ for the slope fields of the columns of `a` and `b`
    /// (full-DOF vectors): ncols(a) × ncols(b), exact for the Hermite slopes. With a = b this
    /// is the foreshortening matrix A(x) of the module docs; (a, b) = (dq, q) gives its
    /// tangent's halves.
    pub fn slope_gram(&self, a: &DMatrix<f64>, b: &DMatrix<f64>, x: f64) -> DMatrix<f64> {
        let mut out = DMatrix::zeros(a.ncols(), b.ncols());
        let Some((last, xi_end)) = self.locate(x) else {
            return out;
        };
        let gauss = gauss_legendre(SLOPE_GAUSS_POINTS);
        for e in 0..=last {
            let el = &self.elements[e];
            let span = if e == last { xi_end } else { 1.0 };
            if span <= 0.0 {
                continue;
            }
            for &(g, wg) in &gauss {
                let xi = g * span;
                let f = field_rows(xi, el.length);
                let sa = self.slopes(a, e, &f);
                let sb = self.slopes(b, e, &f);
                let w = wg * span * el.length;
                out.gemm(w, &sa.transpose(), &sb, 1.0);
            }
        }
        out
    }

    /// The slope rows (v′, w′) of the columns of `q_full` in element `e`: 2 × ncols.
    fn slopes(
        &self,
        q_full: &DMatrix<f64>,
        e: usize,
        f: &super::element::FieldRows,
    ) -> DMatrix<f64> {
        let nc = q_full.ncols();
        let mut out = DMatrix::zeros(2, nc);
        for a in 0..NDOF {
            let (cv, cw) = (f.v_x[a], f.w_x[a]);
            if cv == 0.0 && cw == 0.0 {
                continue;
            }
            let qrow = q_full.row(Self::global_dof(e, a));
            for j in 0..nc {
                out[(0, j)] += cv * qrow[j];
                out[(1, j)] += cw * qrow[j];
            }
        }
        out
    }
}
