//! Section stage: ply angles of the four laminated walls of a box-beam spar → the 6×6 section
//! stiffness K (PHYSICS.md §0.4 ordering e = [u′, γ_η, γ_ζ, φ′, κ_f, κ_l]), its 13 constants,
//! their exact derivatives with respect to every design-variable ply angle, and the spar's mass
//! per length and mass moments.
//!
//! Chain (PHYSICS.md §1, §2; DESIGN.md §1):
//!
//! ```text
//! θ_k ─► Q̄(θ_k) (lamina, §1.2) ─► A, B, D (laminate, §1.4) ─► a, b, c with N_ss = 0 (§2.3)
//!     ─► K_ij = ∮ [a E_i E_j + b(E_i G_j + G_i E_j) + c G_i G_j] ds  (box_beam, §2.5)
//!        with the free-warping (BAB) classical block by default (hybrid model, §2.5)
//! ```
//!
//! Derivatives: the whole chain is generic over a dual number; each design variable θ_j (in
//! degrees) is seeded with ε = 1, so dK/dθ_j comes out **per degree**. A ply written `"-theta1"`
//! contributes with sign −1 automatically (§1.4, s_k).
//!
//! Entry points: [`evaluate`] (typed), [`evaluate_json`] (the JSON contract), [`preset`] and
//! [`preset_names`], [`set_design_variable`] for sweeps.

pub mod box_beam;
pub mod lamina;
pub mod laminate;
pub mod notation;
pub mod presets;
pub mod spec;

pub use box_beam::{SectionModel, WallId};
pub use lamina::Material;
pub use notation::{parse_laminate, NotationError, PlyAngle};
pub use presets::{preset, preset_description, preset_names};
pub use spec::{AngleConvention, ResolvedSpar, SparSpec, WallSpec};

use crate::spec::{escape_token, ValidationErrors};
use crate::units::DEG;
use box_beam::{box_segments, contour_stiffness, MidLine, WallSection};
use laminate::{laminate, Laminate, MembraneConstants};
use nalgebra::{Matrix4, Matrix6};
use num_dual::{Dual64, DualNum, DualSVec64};
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;

/// What to do when a wall laminate has extension–bending coupling B ≠ 0 (§1.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SymmetryCheck {
    /// Ignore B.
    Off,
    /// Record a warning in [`SectionResult::warnings`] (default: unsymmetric test walls are legitimate).
    #[default]
    Warn,
    /// Reject the spar (used for the paper presets, whose walls are all `…]_s`).
    Error,
}

/// Settings of the section analysis, with documented defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionOptions {
    /// Hybrid (default) or pure assumed-shape model (§2.5).
    pub model: SectionModel,
    /// Segments per wall in the contour integral (the integrand is exact per segment, so 1 is
    /// already exact for uniform walls; default 1).
    pub segments_per_wall: usize,
    /// The |B| ≈ 0 check of §1.4.
    pub symmetry_check: SymmetryCheck,
    /// Threshold on max|B_ij| / (max|A_ij|·H) above which a wall counts as unsymmetric.
    pub symmetry_tolerance: f64,
}

impl Default for SectionOptions {
    fn default() -> Self {
        SectionOptions {
            model: SectionModel::Hybrid,
            segments_per_wall: 1,
            symmetry_check: SymmetryCheck::Warn,
            symmetry_tolerance: 1e-9,
        }
    }
}

impl SectionOptions {
    /// Defaults with the symmetry check as an error (the paper presets).
    pub fn strict() -> Self {
        SectionOptions {
            symmetry_check: SymmetryCheck::Error,
            ..Self::default()
        }
    }
}

/// Spar mass per length and mass moments about the box centre, from the ply density
/// (thin-wall mid-line rectangles: each wall is a strip of mid-line length × thickness).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionMass {
    /// m = ∫ρ dA, kg/m.
    pub mass_per_length: f64,
    /// ∫ρη dA, kg (chordwise first moment; m·e_g for the spar alone).
    pub first_moment_eta: f64,
    /// ∫ρζ dA, kg.
    pub first_moment_zeta: f64,
    /// ∫ρζ² dA, kg·m (about the chord line η; m·k_m1²).
    pub inertia_flap: f64,
    /// ∫ρη² dA, kg·m (about the normal ζ; m·k_m2²).
    pub inertia_lag: f64,
}

impl SectionMass {
    /// Polar mass moment about the box centre ∫ρ(η² + ζ²) dA, kg·m.
    pub fn polar(&self) -> f64 {
        self.inertia_flap + self.inertia_lag
    }
}

/// Properties of one evaluated wall.
#[derive(Debug, Clone, PartialEq)]
pub struct WallProperties {
    pub wall: WallId,
    pub plies: usize,
    pub laminate: Laminate<f64>,
    pub membrane: MembraneConstants<f64>,
}

/// Result of [`evaluate`]: SI stiffness, per-degree derivatives, mass.
#[derive(Debug, Clone, PartialEq)]
pub struct SectionResult {
    /// 6×6 section stiffness about the box centre, SI (N, N·m, N·m²), §0.4 ordering.
    pub stiffness: Matrix6<f64>,
    /// dK/dθ_j per degree, for every design variable of the document.
    pub derivatives: BTreeMap<String, Matrix6<f64>>,
    pub mass: SectionMass,
    /// Walls in contour order R, T, L, B.
    pub walls: Vec<WallProperties>,
    pub model: SectionModel,
    pub warnings: Vec<String>,
}

/// The 13 section constants in the paper's names (SI, or nondimensional after
/// [`SectionConstants::nondimensional`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SectionConstants {
    pub ea: f64,
    pub gj: f64,
    /// Flap bending, K55.
    pub ei_y: f64,
    /// Lag bending, K66.
    pub ei_z: f64,
    /// Chordwise (η) shear, K22.
    pub ga_y: f64,
    /// Normal (ζ) shear, K33.
    pub ga_z: f64,
    pub k12: f64,
    pub k13: f64,
    pub k14: f64,
    pub k25: f64,
    pub k36: f64,
    pub k45: f64,
    pub k46: f64,
}

/// JSON keys of the constants, in output order, with their (row, column) in K.
pub const CONSTANT_KEYS: [(&str, usize, usize); 13] = [
    ("EA", 0, 0),
    ("GJ", 3, 3),
    ("EIy", 4, 4),
    ("EIz", 5, 5),
    ("GAy", 1, 1),
    ("GAz", 2, 2),
    ("K12", 0, 1),
    ("K13", 0, 2),
    ("K14", 0, 3),
    ("K25", 1, 4),
    ("K36", 2, 5),
    ("K45", 3, 4),
    ("K46", 3, 5),
];

impl SectionConstants {
    /// Pick the 13 constants out of a 6×6 stiffness (or stiffness derivative).
    pub fn from_matrix(k: &Matrix6<f64>) -> Self {
        SectionConstants {
            ea: k[(0, 0)],
            gj: k[(3, 3)],
            ei_y: k[(4, 4)],
            ei_z: k[(5, 5)],
            ga_y: k[(1, 1)],
            ga_z: k[(2, 2)],
            k12: k[(0, 1)],
            k13: k[(0, 2)],
            k14: k[(0, 3)],
            k25: k[(1, 4)],
            k36: k[(2, 5)],
            k45: k[(3, 4)],
            k46: k[(3, 5)],
        }
    }

    /// Values in [`CONSTANT_KEYS`] order.
    pub fn values(&self) -> [f64; 13] {
        [
            self.ea, self.gj, self.ei_y, self.ei_z, self.ga_y, self.ga_z, self.k12, self.k13,
            self.k14, self.k25, self.k36, self.k45, self.k46,
        ]
    }

    /// Nondimensional constants (§0.2): K_ij / (m0 Ω² R^(2+n_i+n_j)), n = 0 for u′ and the
    /// shears, 1 for φ′ and the curvatures. `m0` in kg/m, `omega` in rad/s, `radius` in m.
    pub fn nondimensional(&self, m0: f64, omega: f64, radius: f64) -> SectionConstants {
        let f0 = m0 * omega * omega * radius * radius; // EA, GA, K12, K13
        let f1 = f0 * radius; // K14, K25, K36
        let f2 = f1 * radius; // GJ, EI, K45, K46
        SectionConstants {
            ea: self.ea / f0,
            gj: self.gj / f2,
            ei_y: self.ei_y / f2,
            ei_z: self.ei_z / f2,
            ga_y: self.ga_y / f0,
            ga_z: self.ga_z / f0,
            k12: self.k12 / f0,
            k13: self.k13 / f0,
            k14: self.k14 / f1,
            k25: self.k25 / f1,
            k36: self.k36 / f1,
            k45: self.k45 / f2,
            k46: self.k46 / f2,
        }
    }

    /// `{"EA": …, …}`.
    pub fn to_json(&self) -> Value {
        let mut m = Map::new();
        for ((key, _, _), v) in CONSTANT_KEYS.iter().zip(self.values()) {
            m.insert((*key).to_string(), crate::json::num(v));
        }
        Value::Object(m)
    }
}

fn matrix_json(k: &Matrix6<f64>) -> Value {
    Value::Array(
        (0..6)
            .map(|i| Value::Array((0..6).map(|j| crate::json::num(k[(i, j)])).collect()))
            .collect(),
    )
}

/// Shear-condensed (Euler–Bernoulli) 4×4 stiffness K_cl on (u′, φ′, κ_f, κ_l), §2.5.
pub fn condensed_classical(k: &Matrix6<f64>) -> Matrix4<f64> {
    let mut arr = [[0.0; 6]; 6];
    for (i, row) in arr.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = k[(i, j)];
        }
    }
    let c = box_beam::condense_shear(&arr);
    Matrix4::from_fn(|i, j| c[i][j])
}

impl SectionResult {
    /// The 13 constants, SI.
    pub fn constants(&self) -> SectionConstants {
        SectionConstants::from_matrix(&self.stiffness)
    }
    /// d(constants)/dθ per degree for design variable `name`.
    pub fn constants_derivative(&self, name: &str) -> Option<SectionConstants> {
        self.derivatives
            .get(name)
            .map(SectionConstants::from_matrix)
    }
    /// Spar mass per length, kg/m.
    pub fn mass_per_length(&self) -> f64 {
        self.mass.mass_per_length
    }
    /// Shear-condensed 4×4 stiffness K_cl (§2.5).
    pub fn condensed_classical(&self) -> Matrix4<f64> {
        condensed_classical(&self.stiffness)
    }
    /// The output document: the 13 constants, `stiffness_matrix`, `mass_per_length`, and with
    /// `with_derivatives` a `derivatives` object per design variable (per degree).
    pub fn to_json(&self, with_derivatives: bool) -> Value {
        let mut out = match self.constants().to_json() {
            Value::Object(m) => m,
            _ => Map::new(),
        };
        out.insert("stiffness_matrix".into(), matrix_json(&self.stiffness));
        out.insert(
            "mass_per_length".into(),
            crate::json::num(self.mass.mass_per_length),
        );
        if with_derivatives {
            let mut d = Map::new();
            for (name, dk) in &self.derivatives {
                let mut m = match SectionConstants::from_matrix(dk).to_json() {
                    Value::Object(m) => m,
                    _ => Map::new(),
                };
                m.insert("stiffness_matrix".into(), matrix_json(dk));
                d.insert(name.clone(), Value::Object(m));
            }
            out.insert("derivatives".into(), Value::Object(d));
        }
        if !self.warnings.is_empty() {
            out.insert("warnings".into(), json!(self.warnings));
        }
        Value::Object(out)
    }
}

/// Angle of a resolved ply in radians for design-variable values `theta_deg` (degrees).
fn ply_angle<T: DualNum<Primitive = f64> + Copy>(p: &spec::ResolvedPly, theta_deg: &[T]) -> T {
    match p.variable {
        Some((i, sign)) => theta_deg[i] * (sign * DEG) + p.fixed_deg * DEG,
        None => T::from(p.fixed_deg * DEG),
    }
}

/// K from the four walls' membrane constants (§2.1–2.5).
fn stiffness_from_membranes<T: DualNum<Primitive = f64> + Copy>(
    spar: &ResolvedSpar,
    membranes: [MembraneConstants<T>; 4],
    options: &SectionOptions,
) -> box_beam::Mat6<T> {
    let t = spar.thicknesses();
    let mid = MidLine::new(spar.outer_width, spar.outer_height, t);
    let walls: [WallSection<T>; 4] = [0, 1, 2, 3].map(|k| WallSection {
        thickness: t[k],
        membrane: membranes[k],
    });
    let segs = box_segments(&mid, &walls, options.segments_per_wall);
    contour_stiffness(&segs, options.model)
}

/// The values pass: full A, B, D of every wall and K.
fn stiffness_values(
    spar: &ResolvedSpar,
    theta_deg: &[f64],
    options: &SectionOptions,
) -> (box_beam::Mat6<f64>, [Laminate<f64>; 4]) {
    let u = spar.material.reduced_stiffness().invariants();
    let lams: [Laminate<f64>; 4] = [0, 1, 2, 3].map(|k| {
        let angles: Vec<f64> = spar.walls[k]
            .iter()
            .map(|p| ply_angle(p, theta_deg))
            .collect();
        laminate(&u, &angles, spar.ply_thickness)
    });
    let k = stiffness_from_membranes(spar, lams.map(|l| l.membrane()), options);
    (k, lams)
}

/// A derivative pass: K as a generic (dual) matrix. Only A enters K (§1.4), and A does not
/// depend on ply depth, so the plies without a design variable are summed once in f64
/// (`fixed_a`) and only the variable plies go through the dual-number Q̄.
fn stiffness_dual<T: DualNum<Primitive = f64> + Copy>(
    spar: &ResolvedSpar,
    fixed_a: &[lamina::Sym3<f64>; 4],
    theta_deg: &[T],
    options: &SectionOptions,
) -> box_beam::Mat6<T> {
    let u = spar.material.reduced_stiffness().invariants();
    let membranes: [MembraneConstants<T>; 4] = [0, 1, 2, 3].map(|k| {
        let angles: Vec<T> = spar.walls[k]
            .iter()
            .filter(|p| p.variable.is_some())
            .map(|p| ply_angle(p, theta_deg))
            .collect();
        let a = laminate::extensional(&u, &fixed_a[k], &angles, spar.ply_thickness);
        laminate::membrane_constants(&a)
    });
    stiffness_from_membranes(spar, membranes, options)
}

/// dK/dθ_j for all N design variables in one pass of an N-component vector dual.
fn derivative_pass<const N: usize>(
    spar: &ResolvedSpar,
    fixed_a: &[lamina::Sym3<f64>; 4],
    values: &[f64],
    options: &SectionOptions,
) -> Vec<Matrix6<f64>> {
    let duals: Vec<DualSVec64<N>> = values
        .iter()
        .enumerate()
        .map(|(i, &v)| DualSVec64::<N>::from_re(v).derivative(i))
        .collect();
    let kd = stiffness_dual(spar, fixed_a, &duals, options);
    let eps: Vec<Vec<nalgebra::SVector<f64, N>>> = kd
        .iter()
        .map(|row| {
            row.iter()
                .map(|d| d.eps.unwrap_generic(nalgebra::Const::<N>, nalgebra::U1))
                .collect()
        })
        .collect();
    (0..N)
        .map(|j| Matrix6::from_fn(|r, c| eps[r][c][j]))
        .collect()
}

/// The A matrix of each wall's plies that carry no design variable.
fn fixed_extensional(spar: &ResolvedSpar) -> [lamina::Sym3<f64>; 4] {
    let u = spar.material.reduced_stiffness().invariants();
    [0, 1, 2, 3].map(|k| {
        let angles: Vec<f64> = spar.walls[k]
            .iter()
            .filter(|p| p.variable.is_none())
            .map(|p| p.fixed_deg * DEG)
            .collect();
        laminate::extensional(&u, &lamina::Sym3::zero(), &angles, spar.ply_thickness)
    })
}

fn to_matrix6(k: &box_beam::Mat6<f64>) -> Matrix6<f64> {
    Matrix6::from_fn(|i, j| k[i][j])
}

/// Thin-wall mass properties of the resolved spar (see [`SectionMass`]).
pub fn section_mass(spar: &ResolvedSpar) -> SectionMass {
    let t = spar.thicknesses();
    let mid = MidLine::new(spar.outer_width, spar.outer_height, t);
    let rho = spar.material.density;
    let (bm, hm) = (mid.width, mid.height);
    let mut m = SectionMass {
        mass_per_length: 0.0,
        first_moment_eta: 0.0,
        first_moment_zeta: 0.0,
        inertia_flap: 0.0,
        inertia_lag: 0.0,
    };
    for (k, w) in WallId::ALL.iter().enumerate() {
        // (centre η, centre ζ, length along η, length along ζ) of the wall's strip.
        let (ce, cz, le, lz) = match w {
            WallId::Right => (bm / 2.0, 0.0, t[k], hm),
            WallId::Left => (-bm / 2.0, 0.0, t[k], hm),
            WallId::Top => (0.0, hm / 2.0, bm, t[k]),
            WallId::Bottom => (0.0, -hm / 2.0, bm, t[k]),
        };
        let dm = rho * le * lz;
        m.mass_per_length += dm;
        m.first_moment_eta += dm * ce;
        m.first_moment_zeta += dm * cz;
        m.inertia_flap += dm * (cz * cz + lz * lz / 12.0);
        m.inertia_lag += dm * (ce * ce + le * le / 12.0);
    }
    m
}

/// Evaluate a spar document: stiffness, per-degree derivatives for every design variable,
/// mass. Bad input gives [`ValidationErrors`] with JSON Pointers relative to the spar document.
pub fn evaluate(
    spar: &SparSpec,
    options: &SectionOptions,
) -> Result<SectionResult, ValidationErrors> {
    let resolved = spar.resolve()?;
    evaluate_resolved(&resolved, options)
}

/// [`evaluate`] on an already validated spar.
pub fn evaluate_resolved(
    spar: &ResolvedSpar,
    options: &SectionOptions,
) -> Result<SectionResult, ValidationErrors> {
    let values: Vec<f64> = spar.variables.iter().map(|(_, v)| *v).collect();
    let (k, lams) = stiffness_values(spar, &values, options);

    let mut warnings = Vec::new();
    let mut errs = ValidationErrors::new();
    let mut walls = Vec::with_capacity(4);
    for (idx, w) in WallId::ALL.iter().enumerate() {
        let lam = lams[idx];
        let ratio = lam.coupling_ratio();
        if options.symmetry_check != SymmetryCheck::Off && ratio > options.symmetry_tolerance {
            let msg = format!(
                "laminate is not symmetric through the thickness: max|B|/(max|A|·H) = {ratio:.3e} (B16 = {:.4e} N, B26 = {:.4e} N)",
                lam.b.m16, lam.b.m26
            );
            match options.symmetry_check {
                SymmetryCheck::Error => errs.push(format!("/walls/{}", w.name()), msg),
                _ => warnings.push(format!("/walls/{}: {msg}", w.name())),
            }
        }
        walls.push(WallProperties {
            wall: *w,
            plies: spar.walls[idx].len(),
            laminate: lam,
            membrane: lam.membrane(),
        });
    }
    errs.into_result()?;

    // A non-finite or non-positive diagonal would mean the inputs escaped validation.
    for (i, row) in k.iter().enumerate() {
        let d = row[i];
        if !(d.is_finite() && d > 0.0) {
            return Err(ValidationErrors::single(
                "",
                format!("section stiffness K{0}{0} = {1} is not positive", i + 1, d),
            ));
        }
    }

    let fixed_a = fixed_extensional(spar);
    // One forward pass carries every design variable at once (a vector dual of static size)
    // for the usual 1–4 variables; more variables fall back to one scalar-dual pass each.
    let d_mats = match values.len() {
        0 => Vec::new(),
        1 => derivative_pass::<1>(spar, &fixed_a, &values, options),
        2 => derivative_pass::<2>(spar, &fixed_a, &values, options),
        3 => derivative_pass::<3>(spar, &fixed_a, &values, options),
        4 => derivative_pass::<4>(spar, &fixed_a, &values, options),
        _ => (0..values.len())
            .map(|j| {
                let duals: Vec<Dual64> = values
                    .iter()
                    .enumerate()
                    .map(|(i, &v)| Dual64::new(v, if i == j { 1.0 } else { 0.0 }))
                    .collect();
                let kd = stiffness_dual(spar, &fixed_a, &duals, options);
                Matrix6::from_fn(|r, c| kd[r][c].eps)
            })
            .collect(),
    };
    let derivatives: BTreeMap<String, Matrix6<f64>> = spar
        .variables
        .iter()
        .map(|(name, _)| name.clone())
        .zip(d_mats)
        .collect();

    Ok(SectionResult {
        stiffness: to_matrix6(&k),
        derivatives,
        mass: section_mass(spar),
        walls,
        model: options.model,
        warnings,
    })
}

/// The JSON contract: spar document in, output document out (default options). Errors carry
/// JSON Pointers relative to the spar document (e.g. `/ply_thickness`, `/walls/top`).
pub fn evaluate_json(spar: &Value, with_derivatives: bool) -> Result<Value, ValidationErrors> {
    evaluate_json_with(spar, &SectionOptions::default(), with_derivatives)
}

/// [`evaluate_json`] with explicit options.
pub fn evaluate_json_with(
    spar: &Value,
    options: &SectionOptions,
    with_derivatives: bool,
) -> Result<Value, ValidationErrors> {
    let spec: SparSpec = crate::spec::from_value(spar)?;
    Ok(evaluate(&spec, options)?.to_json(with_derivatives))
}

/// Set design variable `name` to `value_deg` (for sweeps). The variable must already be in
/// `design_variables` or be referenced by a wall; the value must be finite.
pub fn set_design_variable(
    spar: &mut SparSpec,
    name: &str,
    value_deg: f64,
) -> Result<(), ValidationErrors> {
    let path = format!("/design_variables/{}", escape_token(name));
    if !value_deg.is_finite() {
        return Err(ValidationErrors::single(
            path,
            format!("must be a finite angle in degrees, got {value_deg}"),
        ));
    }
    if !spar.design_variables.contains_key(name) && !spar.references(name) {
        return Err(ValidationErrors::single(
            path,
            format!("unknown design variable '{name}': no wall references it"),
        ));
    }
    spar.design_variables.insert(name.to_string(), value_deg);
    Ok(())
}
