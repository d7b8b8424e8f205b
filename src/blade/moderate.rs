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

use super::element::{field_rows, gauss_legendre, FieldRows};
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
        let Some((e, xi)) = self.locate(x) else {
            return DMatrix::zeros(6, q_full.ncols());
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
        self.element_rows_of(e, &rows, q_full)
    }

    /// ∫_e^x (a_v′ᵀ b_v′ + a_w′ᵀ b_w′) dξ for the slope fields of the columns of `a` and `b`
    /// (full-DOF vectors) at every radius of `xs`: ncols(a) × ncols(b) each, exact for the
    /// Hermite slopes. With a = b these are the foreshortening matrices A(x) of the module docs;
    /// (a, b) = (dq, q) gives half of their tangent. One sweep from the root: each whole element
    /// is integrated once and the integrals accumulated, so the cost grows with the elements
    /// plus the stations, not with their product (the modal model asks at every span point).
    pub fn slope_grams(&self, a: &DMatrix<f64>, b: &DMatrix<f64>, xs: &[f64]) -> Vec<DMatrix<f64>> {
        let zero = || DMatrix::zeros(a.ncols(), b.ncols());
        let gauss = gauss_legendre(SLOPE_GAUSS_POINTS);
        // ∫ over [ξ = 0, ξ = span] of element e.
        let partial = |e: usize, span: f64| {
            let mut out = zero();
            let el = &self.elements[e];
            if span > 0.0 {
                for &(g, wg) in &gauss {
                    let f = field_rows(g * span, el.length);
                    let (sa, sb) = (self.slopes(a, e, &f), self.slopes(b, e, &f));
                    out.gemm(wg * span * el.length, &sa.transpose(), &sb, 1.0);
                }
            }
            out
        };
        // before[e] = ∫ from the root to element e's inboard end.
        let mut before = Vec::with_capacity(self.elements.len());
        let mut acc = zero();
        for e in 0..self.elements.len() {
            before.push(acc.clone());
            acc += partial(e, 1.0);
        }
        xs.iter()
            .map(|&x| match self.locate(x) {
                Some((e, xi)) => &before[e] + partial(e, xi),
                None => zero(),
            })
            .collect()
    }

    /// The slope rows (v′, w′) of the columns of `q_full` in element `e`: 2 × ncols.
    fn slopes(&self, q_full: &DMatrix<f64>, e: usize, f: &FieldRows) -> DMatrix<f64> {
        self.element_rows_of(e, &[f.v_x, f.w_x], q_full)
    }
}
