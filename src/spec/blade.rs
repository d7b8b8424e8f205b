//! Blade structural description (DESIGN.md §3.2, PHYSICS.md §0.4, §3) and discretization.
//!
//! The section stiffness comes either from explicit `section_constants` (SI, the paper's names:
//! EA, GJ, EIy flap, EIz lag, GAy chordwise, GAz normal, couplings K12 … K46) or from a `spar`
//! document evaluated by the section stage ([`spar_stiffness`]). The conversion to the
//! nondimensional [`BladeModel`](crate::blade::BladeModel) goes through [`Nondim`] (§0.5).
//! Validation paths are relative to the blade object (`/section_constants/EA`).

use super::rotor::{Nondim, RotorSpec};
use super::ValidationErrors;
use crate::blade::{BladeModel, SectionProps};
use crate::units::DEG;
use nalgebra::Matrix6;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Section constants in SI (N, N·m, N·m²), ordering of PHYSICS.md §0.4.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct SectionConstantsSpec {
    pub EA: f64,
    pub GJ: f64,
    /// Flap bending stiffness (about the chord line), N·m².
    pub EIy: f64,
    /// Lag bending stiffness, N·m².
    pub EIz: f64,
    /// Chordwise shear stiffness, N.
    pub GAy: f64,
    /// Normal (flapwise) shear stiffness, N.
    pub GAz: f64,
    #[serde(default)]
    pub K12: f64,
    #[serde(default)]
    pub K13: f64,
    #[serde(default)]
    pub K14: f64,
    #[serde(default)]
    pub K25: f64,
    #[serde(default)]
    pub K36: f64,
    #[serde(default)]
    pub K45: f64,
    #[serde(default)]
    pub K46: f64,
}

impl SectionConstantsSpec {
    /// The symmetric 6×6 matrix (SI).
    pub fn matrix(&self) -> Matrix6<f64> {
        let mut k = Matrix6::zeros();
        let diag = [self.EA, self.GAy, self.GAz, self.GJ, self.EIy, self.EIz];
        for (i, d) in diag.iter().enumerate() {
            k[(i, i)] = *d;
        }
        let off = [
            (0, 1, self.K12),
            (0, 2, self.K13),
            (0, 3, self.K14),
            (1, 4, self.K25),
            (2, 5, self.K36),
            (3, 4, self.K45),
            (3, 5, self.K46),
        ];
        for (i, j, v) in off {
            k[(i, j)] = v;
            k[(j, i)] = v;
        }
        k
    }

    /// Finite, positive diagonal and a positive-definite matrix; paths relative to this object.
    pub fn validate(&self) -> Result<(), ValidationErrors> {
        let mut e = ValidationErrors::new();
        let all = [
            ("EA", self.EA),
            ("GJ", self.GJ),
            ("EIy", self.EIy),
            ("EIz", self.EIz),
            ("GAy", self.GAy),
            ("GAz", self.GAz),
            ("K12", self.K12),
            ("K13", self.K13),
            ("K14", self.K14),
            ("K25", self.K25),
            ("K36", self.K36),
            ("K45", self.K45),
            ("K46", self.K46),
        ];
        for (i, (name, v)) in all.iter().enumerate() {
            if !v.is_finite() {
                e.push(format!("/{name}"), "must be finite");
            } else if i < 6 && *v <= 0.0 {
                e.push(format!("/{name}"), "must be positive");
            }
        }
        if e.is_empty() {
            check_positive_definite(&self.matrix(), &mut e, "");
        }
        e.into_result()
    }
}

/// Push an error at `path` unless K is symmetric positive definite (diagonally scaled test, so
/// the mixed units of the entries do not matter).
fn check_positive_definite(k: &Matrix6<f64>, e: &mut ValidationErrors, path: &str) {
    let d: Vec<f64> = (0..6).map(|i| k[(i, i)]).collect();
    if d.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        e.push(path, "section stiffness needs a positive diagonal");
        return;
    }
    let s = Matrix6::from_fn(|i, j| k[(i, j)] / (d[i] * d[j]).sqrt());
    if nalgebra::Cholesky::new(s).is_none() {
        e.push(
            path,
            "section stiffness matrix is not positive definite (couplings too large)",
        );
    }
}

/// The section stage's entry: a spar document → (6×6 SI stiffness, structural mass kg/m).
/// Paths in errors are relative to the spar document.
pub fn spar_stiffness(spar: &Value) -> Result<(Matrix6<f64>, f64), ValidationErrors> {
    let spec: crate::section::SparSpec = super::from_value(spar)?;
    let result = crate::section::evaluate(&spec, &crate::section::SectionOptions::default())?;
    Ok((result.stiffness, result.mass_per_length()))
}

/// Per-element overrides for a piecewise blade (root to tip).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BladeElementSpec {
    /// Element length as a fraction of the blade span (R − e); the fractions add up to 1.
    pub span_fraction: f64,
    #[serde(default)]
    pub section_constants: Option<SectionConstantsSpec>,
    #[serde(default)]
    pub spar: Option<Value>,
    #[serde(default)]
    pub mass_per_length: Option<f64>,
    #[serde(default)]
    pub radius_of_gyration: Option<f64>,
    #[serde(default)]
    pub km1: Option<f64>,
    #[serde(default)]
    pub km2: Option<f64>,
    #[serde(default)]
    pub cg_offset: Option<f64>,
}

/// The blade (SI).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BladeSpec {
    #[serde(default)]
    pub section_constants: Option<SectionConstantsSpec>,
    #[serde(default)]
    pub spar: Option<Value>,
    /// Mass per length m, kg/m.
    pub mass_per_length: f64,
    /// Polar mass radius of gyration about the EA, k_m (m); taken as k_m2 with k_m1 = 0 (§11.2).
    #[serde(default)]
    pub radius_of_gyration: Option<f64>,
    /// Mass radius of gyration about the chord line, m.
    #[serde(default)]
    pub km1: Option<f64>,
    /// Mass radius of gyration about the normal to the chord, m.
    #[serde(default)]
    pub km2: Option<f64>,
    /// Mass-centre offset ahead of the EA, m.
    #[serde(default)]
    pub cg_offset: f64,
    #[serde(default)]
    pub elements: Option<Vec<BladeElementSpec>>,
}

fn default_space_elements() -> usize {
    5
}

/// Discretization (PHYSICS.md §11.1: the paper uses 5 space elements, 4 time elements, 8 trim
/// modes and 7 stability modes).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiscretizationSpec {
    #[serde(default = "default_space_elements")]
    pub space_elements: usize,
    #[serde(default)]
    pub time_elements: Option<usize>,
    #[serde(default)]
    pub trim_modes: Option<usize>,
    #[serde(default)]
    pub stability_modes: Option<usize>,
}

impl Default for DiscretizationSpec {
    fn default() -> Self {
        Self {
            space_elements: default_space_elements(),
            time_elements: None,
            trim_modes: None,
            stability_modes: None,
        }
    }
}

/// Stiffness source of one section: explicit constants or a spar; path prefix `at`.
fn section_matrix(
    constants: &Option<SectionConstantsSpec>,
    spar: &Option<Value>,
    at: &str,
) -> Result<Option<Matrix6<f64>>, ValidationErrors> {
    match (constants, spar) {
        (Some(_), Some(_)) => Err(ValidationErrors::single(
            format!("{at}/spar"),
            "give either `section_constants` or `spar`, not both",
        )),
        (Some(c), None) => {
            c.validate()
                .map_err(|e| e.prefixed(&format!("{at}/section_constants")))?;
            Ok(Some(c.matrix()))
        }
        (None, Some(s)) => {
            let (k, _mass) = spar_stiffness(s).map_err(|e| e.prefixed(&format!("{at}/spar")))?;
            let mut e = ValidationErrors::new();
            check_positive_definite(&k, &mut e, &format!("{at}/spar"));
            e.into_result()?;
            Ok(Some(k))
        }
        (None, None) => Ok(None),
    }
}

/// (k_m1, k_m2) in m from `radius_of_gyration` or `km1`/`km2`.
fn gyration(
    rg: Option<f64>,
    km1: Option<f64>,
    km2: Option<f64>,
    at: &str,
) -> Result<Option<(f64, f64)>, ValidationErrors> {
    let mut e = ValidationErrors::new();
    let check = |p: &str, v: f64, e: &mut ValidationErrors| {
        if !(v.is_finite() && v >= 0.0) {
            e.push(format!("{at}/{p}"), "must be non-negative and finite (m)");
        }
    };
    let out = match (rg, km1, km2) {
        (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
            e.push(
                format!("{at}/radius_of_gyration"),
                "give either `radius_of_gyration` or `km1`/`km2`, not both",
            );
            None
        }
        (Some(k), None, None) => {
            check("radius_of_gyration", k, &mut e);
            if k == 0.0 {
                e.push(format!("{at}/radius_of_gyration"), "must be positive");
            }
            Some((0.0, k))
        }
        (None, None, None) => None,
        (None, a, b) => {
            let (a, b) = (a.unwrap_or(0.0), b.unwrap_or(0.0));
            check("km1", a, &mut e);
            check("km2", b, &mut e);
            if a == 0.0 && b == 0.0 {
                e.push(format!("{at}/km2"), "torsional inertia must be positive");
            }
            Some((a, b))
        }
    };
    e.into_result()?;
    Ok(out)
}

impl BladeSpec {
    /// Build the nondimensional blade model. Paths relative to the document root: the rotor is at
    /// `/rotor`, the blade at `/blade`, the discretization at `/discretization`.
    pub fn to_model(
        &self,
        rotor: &RotorSpec,
        disc: &DiscretizationSpec,
    ) -> Result<(BladeModel, Nondim), ValidationErrors> {
        let mut errs = ValidationErrors::new();
        if let Err(e) = rotor.validate() {
            errs.extend(e.prefixed("/rotor"));
        }
        if !(self.mass_per_length.is_finite() && self.mass_per_length > 0.0) {
            errs.push(
                "/blade/mass_per_length",
                "must be positive and finite (kg/m)",
            );
        }
        if !self.cg_offset.is_finite() {
            errs.push("/blade/cg_offset", "must be finite (m)");
        }
        let n_space = disc.space_elements;
        if self.elements.is_none() && !(1..=crate::blade::MAX_ELEMENTS).contains(&n_space) {
            errs.push(
                "/discretization/space_elements",
                format!("must be between 1 and {}", crate::blade::MAX_ELEMENTS),
            );
        }
        let k_blade = match section_matrix(&self.section_constants, &self.spar, "/blade") {
            Ok(k) => k,
            Err(e) => {
                errs.extend(e);
                None
            }
        };
        let g_blade = match gyration(self.radius_of_gyration, self.km1, self.km2, "/blade") {
            Ok(g) => g,
            Err(e) => {
                errs.extend(e);
                None
            }
        };
        errs.clone().into_result()?;
        let omega = rotor.omega()?;
        let r = rotor.radius;
        let m0 = rotor
            .reference_mass_per_length
            .unwrap_or(self.mass_per_length);
        let nd = Nondim {
            radius: r,
            omega,
            m0,
        };
        let e_bar = rotor.root_offset / r;
        let twist_rate = rotor.twist_deg.unwrap_or(0.0) * DEG / (1.0 - e_bar);

        // (span fraction, stiffness SI, mass, (km1, km2), e_g) per element
        type Row = (f64, Option<Matrix6<f64>>, f64, Option<(f64, f64)>, f64);
        let mut rows: Vec<Row> = Vec::new();
        match &self.elements {
            None => {
                for _ in 0..n_space {
                    rows.push((
                        1.0 / n_space as f64,
                        k_blade,
                        self.mass_per_length,
                        g_blade,
                        self.cg_offset,
                    ));
                }
            }
            Some(list) => {
                if list.is_empty() || list.len() > crate::blade::MAX_ELEMENTS {
                    errs.push(
                        "/blade/elements",
                        format!("give 1 to {} elements", crate::blade::MAX_ELEMENTS),
                    );
                }
                let mut sum = 0.0;
                for (i, el) in list.iter().enumerate() {
                    let at = format!("/blade/elements/{i}");
                    if !(el.span_fraction.is_finite() && el.span_fraction > 0.0) {
                        errs.push(format!("{at}/span_fraction"), "must be positive");
                    }
                    sum += el.span_fraction;
                    let k = match section_matrix(&el.section_constants, &el.spar, &at) {
                        Ok(k) => k.or(k_blade),
                        Err(e) => {
                            errs.extend(e);
                            k_blade
                        }
                    };
                    let g = match gyration(el.radius_of_gyration, el.km1, el.km2, &at) {
                        Ok(g) => g.or(g_blade),
                        Err(e) => {
                            errs.extend(e);
                            g_blade
                        }
                    };
                    let m = el.mass_per_length.unwrap_or(self.mass_per_length);
                    if !(m.is_finite() && m > 0.0) {
                        errs.push(
                            format!("{at}/mass_per_length"),
                            "must be positive and finite",
                        );
                    }
                    let eg = el.cg_offset.unwrap_or(self.cg_offset);
                    if !eg.is_finite() {
                        errs.push(format!("{at}/cg_offset"), "must be finite");
                    }
                    rows.push((el.span_fraction, k, m, g, eg));
                }
                if errs.is_empty() && (sum - 1.0).abs() > 1e-6 {
                    errs.push(
                        "/blade/elements",
                        format!("span fractions add up to {sum}, not 1"),
                    );
                }
            }
        }
        for (i, row) in rows.iter().enumerate() {
            if row.1.is_none() {
                let p = if self.elements.is_some() {
                    format!("/blade/elements/{i}")
                } else {
                    "/blade".into()
                };
                errs.push(
                    format!("{p}/section_constants"),
                    "missing: give `section_constants` or `spar`",
                );
                break;
            }
        }
        for (i, row) in rows.iter().enumerate() {
            if row.3.is_none() {
                let p = if self.elements.is_some() {
                    format!("/blade/elements/{i}")
                } else {
                    "/blade".into()
                };
                errs.push(
                    format!("{p}/radius_of_gyration"),
                    "missing: give `radius_of_gyration` or `km1`/`km2`",
                );
                break;
            }
        }
        errs.clone().into_result()?;
        let span = 1.0 - e_bar;
        let total: f64 = rows.iter().map(|r| r.0).sum();
        let elements: Vec<(f64, SectionProps)> = rows
            .into_iter()
            .map(|(f, k, m, g, eg)| {
                let (km1, km2) = g.unwrap_or((0.0, 0.0));
                (
                    f / total * span,
                    SectionProps {
                        stiffness: nd.stiffness(&k.unwrap_or_else(Matrix6::identity)),
                        mass: m / m0,
                        cg_offset: eg / r,
                        km1: km1 / r,
                        km2: km2 / r,
                        twist_rate,
                    },
                )
            })
            .collect();
        let model = BladeModel::from_elements(e_bar, elements).map_err(|e| match e {
            crate::blade::BladeError::InvalidInput { field, message } => {
                ValidationErrors::single(format!("/blade/{field}"), message)
            }
            other => ValidationErrors::single("/blade", other.to_string()),
        })?;
        Ok((model, nd))
    }
}

/// The section stage's per-degree stiffness derivatives of one spar document, keyed by design
/// variable (SI).
fn spar_derivatives(
    spar: &Value,
    at: &str,
) -> Result<std::collections::BTreeMap<String, Matrix6<f64>>, ValidationErrors> {
    let spec: crate::section::SparSpec =
        super::from_value(spar).map_err(|e| e.prefixed(&format!("{at}/spar")))?;
    let result = crate::section::evaluate(&spec, &crate::section::SectionOptions::default())
        .map_err(|e| e.prefixed(&format!("{at}/spar")))?;
    Ok(result.derivatives)
}

impl BladeSpec {
    /// d K_sec/dθ_j (nondimensional, per degree) for every design variable of the blade's spar
    /// documents, element by element (root to tip; zero where an element's stiffness does not
    /// depend on the variable), in the order of the variable names.
    pub fn stiffness_derivatives(
        &self,
        nd: &Nondim,
        n_elements: usize,
    ) -> Result<Vec<(String, crate::blade::StiffnessDerivative)>, ValidationErrors> {
        use crate::blade::StiffnessDerivative;
        use std::collections::BTreeMap;
        let blade = match &self.spar {
            Some(s) => spar_derivatives(s, "/blade")?,
            None => BTreeMap::new(),
        };
        let Some(list) = &self.elements else {
            return Ok(blade
                .into_iter()
                .map(|(name, d)| (name, StiffnessDerivative::Uniform(nd.stiffness(&d))))
                .collect());
        };
        // Per element: its own spar, else the blade's (when it has no constants of its own).
        let mut per: Vec<BTreeMap<String, Matrix6<f64>>> = Vec::with_capacity(list.len());
        for (i, el) in list.iter().enumerate() {
            per.push(match (&el.spar, &el.section_constants) {
                (Some(s), _) => spar_derivatives(s, &format!("/blade/elements/{i}"))?,
                (None, Some(_)) => BTreeMap::new(),
                (None, None) => blade.clone(),
            });
        }
        let mut names: Vec<String> = per.iter().flat_map(|m| m.keys().cloned()).collect();
        names.sort();
        names.dedup();
        debug_assert_eq!(per.len(), n_elements);
        Ok(names
            .into_iter()
            .map(|name| {
                let mats = per
                    .iter()
                    .map(|m| {
                        m.get(&name)
                            .map(|d| nd.stiffness(d))
                            .unwrap_or_else(Matrix6::zeros)
                    })
                    .collect();
                (name, StiffnessDerivative::PerElement(mats))
            })
            .collect())
    }
}
