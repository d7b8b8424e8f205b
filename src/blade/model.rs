//! The nondimensional blade (PHYSICS.md §0.2, §3): elements from the root offset e to the tip
//! x̄ = 1, each with its section properties; quadrature stations and the field-recovery map used
//! by the response and loads stages.
//!
//! Built-in pitch θ_b(x) = ∫₀ˣ θ_tw dx (twist measured from the rotation axis, §0.1:
//! θ₁ = θ_c + θ_tw·x + φ), continuous across elements with piecewise twist rates.

use super::element::{field_rows, gauss_legendre, EVec, SectionProps, NDOF};
use super::error::BladeError;
use super::Assembled;
use nalgebra::DMatrix;

/// Largest element count accepted (a guard against unreasonable requests).
pub const MAX_ELEMENTS: usize = 200;

/// One element of the blade: inboard end x0 (from the rotation axis), length, properties.
#[derive(Debug, Clone, PartialEq)]
pub struct BladeElement {
    pub x0: f64,
    pub length: f64,
    pub props: SectionProps,
}

/// A cantilevered (hingeless) rotating blade, nondimensional (§0.2).
#[derive(Debug, Clone, PartialEq)]
pub struct BladeModel {
    pub(crate) root_offset: f64,
    pub(crate) elements: Vec<BladeElement>,
    /// Built-in pitch at each element's inboard end, θ_b(x0), rad.
    pub(crate) builtin_pitch: Vec<f64>,
    pub(crate) gauss_points: usize,
}

/// Check one set of section properties; `field` prefixes the error (e.g. `elements/2`).
pub fn validate_props(p: &SectionProps, field: &str) -> Result<(), BladeError> {
    let bad = |f: &str, m: &str| BladeError::invalid(format!("{field}{f}"), m);
    if p.stiffness.iter().any(|v| !v.is_finite()) {
        return Err(bad("stiffness", "non-finite entry"));
    }
    let asym = (p.stiffness - p.stiffness.transpose()).amax();
    if asym > 1e-9 * p.stiffness.amax() {
        return Err(bad(
            "stiffness",
            "section stiffness matrix is not symmetric",
        ));
    }
    if nalgebra::Cholesky::new(p.stiffness).is_none() {
        return Err(bad(
            "stiffness",
            "section stiffness matrix is not positive definite",
        ));
    }
    if !(p.mass.is_finite() && p.mass > 0.0) {
        return Err(bad("mass", "mass per length must be positive and finite"));
    }
    for (name, v) in [("km1", p.km1), ("km2", p.km2)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(bad(
                name,
                "radius of gyration must be non-negative and finite",
            ));
        }
    }
    if p.km1 == 0.0 && p.km2 == 0.0 {
        return Err(bad(
            "km2",
            "torsional inertia must be positive (k_m1² + k_m2² > 0)",
        ));
    }
    if !p.cg_offset.is_finite() {
        return Err(bad("cg_offset", "must be finite"));
    }
    if !p.twist_rate.is_finite() {
        return Err(bad("twist_rate", "must be finite"));
    }
    Ok(())
}

impl BladeModel {
    /// `n_elements` equal elements from the root offset e (= e/R) to the tip, uniform properties.
    pub fn uniform(
        n_elements: usize,
        root_offset: f64,
        props: SectionProps,
    ) -> Result<Self, BladeError> {
        if !(1..=MAX_ELEMENTS).contains(&n_elements) {
            return Err(BladeError::invalid(
                "n_elements",
                format!("must be between 1 and {MAX_ELEMENTS}, got {n_elements}"),
            ));
        }
        if !(root_offset.is_finite() && (0.0..0.9).contains(&root_offset)) {
            return Err(BladeError::invalid(
                "root_offset",
                "must be in [0, 0.9) (fraction of R)",
            ));
        }
        let l = (1.0 - root_offset) / n_elements as f64;
        let elements = (0..n_elements)
            .map(|_| (l, props.clone()))
            .collect::<Vec<_>>();
        Self::from_elements(root_offset, elements)
    }

    /// Piecewise properties: `(length, props)` per element, root to tip; lengths sum to 1 − e.
    pub fn from_elements(
        root_offset: f64,
        elements: Vec<(f64, SectionProps)>,
    ) -> Result<Self, BladeError> {
        if elements.is_empty() || elements.len() > MAX_ELEMENTS {
            return Err(BladeError::invalid(
                "n_elements",
                format!(
                    "must be between 1 and {MAX_ELEMENTS}, got {}",
                    elements.len()
                ),
            ));
        }
        if !(root_offset.is_finite() && (0.0..0.9).contains(&root_offset)) {
            return Err(BladeError::invalid(
                "root_offset",
                "must be in [0, 0.9) (fraction of R)",
            ));
        }
        let mut x = root_offset;
        let mut out = Vec::with_capacity(elements.len());
        let mut builtin = Vec::with_capacity(elements.len());
        // Twist is measured from the rotation axis: the first element's rate extends inboard.
        let mut theta = elements[0].1.twist_rate * root_offset;
        for (i, (l, p)) in elements.into_iter().enumerate() {
            if !(l.is_finite() && l > 0.0) {
                return Err(BladeError::invalid(
                    format!("elements/{i}/length"),
                    "must be positive",
                ));
            }
            validate_props(&p, &format!("elements/{i}/"))?;
            builtin.push(theta);
            theta += p.twist_rate * l;
            out.push(BladeElement {
                x0: x,
                length: l,
                props: p,
            });
            x += l;
        }
        if (x - 1.0).abs() > 1e-9 {
            return Err(BladeError::invalid(
                "elements",
                format!("element lengths must add up to 1 − e; they end at x̄ = {x}"),
            ));
        }
        Ok(Self {
            root_offset,
            elements: out,
            builtin_pitch: builtin,
            gauss_points: 6,
        })
    }

    /// Gauss points per element for the element integrals (4–6 recommended, §3.2; 2–10 accepted).
    pub fn with_gauss_points(mut self, n: usize) -> Result<Self, BladeError> {
        if !(2..=10).contains(&n) {
            return Err(BladeError::invalid(
                "gauss_points",
                "must be between 2 and 10",
            ));
        }
        self.gauss_points = n;
        Ok(self)
    }

    pub fn elements(&self) -> &[BladeElement] {
        &self.elements
    }
    pub fn root_offset(&self) -> f64 {
        self.root_offset
    }
    pub fn n_elements(&self) -> usize {
        self.elements.len()
    }
    /// Number of DOFs before boundary conditions and condensation: 11 N + 8.
    pub fn n_full(&self) -> usize {
        11 * self.elements.len() + 8
    }

    /// Built-in pitch θ_b(x) (rad) at radius x.
    pub fn builtin_pitch_at(&self, x: f64) -> f64 {
        match self.locate(x) {
            Some((e, xi)) => {
                self.builtin_pitch[e]
                    + self.elements[e].props.twist_rate * xi * self.elements[e].length
            }
            None => 0.0,
        }
    }

    /// Element index and local coordinate of radius x, or None outside [e, 1].
    pub(crate) fn locate(&self, x: f64) -> Option<(usize, f64)> {
        let tol = 1e-12;
        if !x.is_finite() || x < self.root_offset - tol || x > 1.0 + tol {
            return None;
        }
        let idx = self
            .elements
            .iter()
            .position(|el| x <= el.x0 + el.length + tol)
            .unwrap_or(self.elements.len() - 1);
        let el = &self.elements[idx];
        Some((idx, ((x - el.x0) / el.length).clamp(0.0, 1.0)))
    }

    /// Global (full) DOF index of local DOF `a` of element `e` (node layout: 11 per node+element:
    /// u v v′ w w′ φ γη γζ at the node, then u₂ u₃ φ_mid of the element).
    pub(crate) fn global_dof(e: usize, a: usize) -> usize {
        let n0 = 11 * e;
        let n1 = 11 * (e + 1);
        const MAP: [(bool, usize); NDOF] = [
            (false, 0),
            (false, 8),
            (false, 9),
            (true, 0), // u1 u2 u3 u4
            (false, 1),
            (false, 2),
            (true, 1),
            (true, 2), // v
            (false, 3),
            (false, 4),
            (true, 3),
            (true, 4), // w
            (false, 5),
            (false, 10),
            (true, 5), // φ
            (false, 6),
            (true, 6), // γη
            (false, 7),
            (true, 7), // γζ
        ];
        let (outer, off) = MAP[a];
        if outer {
            n1 + off
        } else {
            n0 + off
        }
    }

    /// Span stations for loads: (x, weight) Gauss points over every element (x from the
    /// rotation axis), so that Σ w f(x) ≈ ∫_e^1 f dx.
    pub fn quadrature(&self, points_per_element: usize) -> Vec<(f64, f64)> {
        let g = gauss_legendre(points_per_element.max(1));
        self.elements
            .iter()
            .flat_map(|el| {
                g.iter()
                    .map(move |&(xi, w)| (el.x0 + xi * el.length, w * el.length))
            })
            .collect()
    }

    /// Linear map from the reduced DOF vector q to the fields at radius x: rows
    /// [u, u′, v, v′, v″, w, w′, w″, φ, φ′] (10 × n_reduced), including the recovery of the
    /// condensed shear DOFs and the root slaves. Zero outside [e, 1] (no blade there).
    pub fn field_matrix(&self, assembled: &Assembled, x: f64) -> DMatrix<f64> {
        self.field_of(&assembled.recovery, x)
    }

    /// The fields [u, u′, v, v′, v″, w, w′, w″, φ, φ′] at radius x of each column of `q_full`
    /// (full-DOF vectors): 10 × ncols. Zero outside [e, 1].
    pub fn field_of(&self, q_full: &DMatrix<f64>, x: f64) -> DMatrix<f64> {
        let Some((e, xi)) = self.locate(x) else {
            return DMatrix::zeros(10, q_full.ncols());
        };
        let f = field_rows(xi, self.elements[e].length);
        let rows = [
            f.u, f.u_x, f.v, f.v_x, f.v_xx, f.w, f.w_x, f.w_xx, f.phi, f.phi_x,
        ];
        self.element_rows_of(e, &rows, q_full)
    }

    /// Σ_a rows[r][a] q_full[global(e, a), j]: element `e`'s interpolation rows (19-vectors)
    /// applied to the columns of `q_full` (rows.len() × ncols).
    pub(crate) fn element_rows_of(
        &self,
        e: usize,
        rows: &[EVec],
        q_full: &DMatrix<f64>,
    ) -> DMatrix<f64> {
        let nc = q_full.ncols();
        let mut out = DMatrix::zeros(rows.len(), nc);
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
}
