//! Global assembly, root boundary conditions and static condensation of the shear DOFs
//! (PHYSICS.md §3.4–§3.5).
//!
//! 1. Assemble the full matrices (11 N + 8 DOFs): `K = K_el + (Ω/Ω_ref)² K_rot`, M, and
//!    `G = (Ω/Ω_ref) G_ref`.
//! 2. Clamp the root (x = e): u = v = w = φ = 0, and make the root slopes slaves of the root
//!    shear strains at the root pitch θ(e) (§3.5):
//!    `v₁′ = γη₁ cosθ − γζ₁ sinθ,  w₁′ = γη₁ sinθ + γζ₁ cosθ`  (q_full = T₁ q₁).
//! 3. Condense every shear DOF (l) onto the rest (m): `X = −K_ll⁻¹ K_lm`, recovery
//!    `R = T₁ [I; X]`, and `K_r = Rᵀ K R = K_mm − K_ml K_ll⁻¹ K_lm` (exact), `M_r = Rᵀ M R`,
//!    `G_r = Rᵀ G R`. The shear DOFs are massless except the two root ones, which inherit the
//!    mass of v₁′, w₁′ through the substitution; for them `Rᵀ M R` is the Guyan reduction
//!    (error ≤ 1e-5 in frequency, §3.5). The internal DOFs (u₂, u₃, φ_mid) are kept.

use super::element::{element_matrices, ElementGeometry, NDOF};
use super::error::BladeError;
use super::model::BladeModel;
use nalgebra::{Cholesky, DMatrix, Dyn};

/// One column of a sparse transformation: (full DOF index, coefficient) pairs.
pub(crate) type SparseCol = Vec<(usize, f64)>;

/// Which displacement field a full DOF belongs to (for energy fractions).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Field {
    Axial,
    Lead,
    Flap,
    Torsion,
    Shear,
}

/// Field of full DOF `i` in the layout of [`BladeModel`] (11 per node + element).
pub fn field_of(i: usize) -> Field {
    match i % 11 {
        0 | 8 | 9 => Field::Axial,
        1 | 2 => Field::Lead,
        3 | 4 => Field::Flap,
        5 | 10 => Field::Torsion,
        _ => Field::Shear,
    }
}

/// Reduced matrices of the blade at one pitch and rotor speed.
#[derive(Debug, Clone)]
pub struct Assembled {
    /// Stiffness in the reduced DOF set, `Rᵀ K R` (symmetric).
    pub k: DMatrix<f64>,
    /// Mass, `Rᵀ M R` (symmetric positive definite).
    pub m: DMatrix<f64>,
    /// Coriolis (gyroscopic, skew), `Rᵀ G R`, for M q̈ + G q̇ + K q = F.
    pub g: DMatrix<f64>,
    /// Recovery map q_full = R q (n_full × n_reduced), shear DOFs and root slaves included.
    pub recovery: DMatrix<f64>,
    /// Full DOF index of each reduced DOF (the masters).
    pub masters: Vec<usize>,
    /// Pitch passed to [`BladeModel::assemble`] (collective, rad; built-in twist is added).
    pub pitch: f64,
    pub omega_ratio: f64,
    /// Full (unreduced) mass matrix, for energy fractions.
    pub(crate) m_full: DMatrix<f64>,
    /// The condensation data needed by exact frequency derivatives.
    pub(crate) cond: Condensation,
}

#[derive(Debug, Clone)]
pub(crate) struct Condensation {
    /// For each shear DOF (level-1 slave), its column of T₁ as (full index, coefficient).
    pub shear_cols: Vec<Vec<(usize, f64)>>,
    /// Cholesky factor of the condensed shear block K_ll.
    pub k_ll: Cholesky<f64, Dyn>,
    /// `M_lm + M_ll X` (n_l × n_m): φᵀ dM_r φ = 2 (M_lx φ)·(dX φ).
    pub m_lx: DMatrix<f64>,
    /// `G_lm + G_ll X` (n_l × n_m): dG_r = dXᵀ G_lx − G_lxᵀ dX (G skew).
    pub g_lx: DMatrix<f64>,
}

/// `Tᵀ A T` for a sparse column list T (each column a few (row, coef) entries).
fn congruence(a: &DMatrix<f64>, cols: &[Vec<(usize, f64)>]) -> DMatrix<f64> {
    let n = cols.len();
    DMatrix::from_fn(n, n, |p, q| {
        let mut s = 0.0;
        for &(i, ti) in &cols[p] {
            for &(j, tj) in &cols[q] {
                s += ti * a[(i, j)] * tj;
            }
        }
        s
    })
}

impl BladeModel {
    /// Element geometries (x0, ℓ, pitch at the inboard end, outboard tension) at collective
    /// `pitch` (rad); the tension is T(x) = ∫ₓ¹ m s ds (Option B, §3.3).
    pub(crate) fn geometries(&self, pitch: f64) -> Vec<ElementGeometry> {
        let n = self.elements.len();
        let mut t_out = vec![0.0; n];
        let mut t = 0.0;
        for e in (0..n).rev() {
            t_out[e] = t;
            let el = &self.elements[e];
            let x1 = el.x0 + el.length;
            t += el.props.mass * (x1 * x1 - el.x0 * el.x0) / 2.0;
        }
        self.elements
            .iter()
            .enumerate()
            .map(|(e, el)| ElementGeometry {
                x0: el.x0,
                length: el.length,
                theta0: pitch + self.builtin_pitch[e],
                tension_outboard: t_out[e],
            })
            .collect()
    }

    /// Level-1 columns of T₁ (masters first, then shear) for root pitch θ_root.
    pub(crate) fn bc_columns(
        &self,
        theta_root: f64,
    ) -> (Vec<SparseCol>, Vec<SparseCol>, Vec<usize>) {
        let n_full = self.n_full();
        let (s, c) = theta_root.sin_cos();
        let mut masters = Vec::new();
        let mut master_cols = Vec::new();
        let mut shear_cols = Vec::new();
        for i in 6..n_full {
            if field_of(i) == Field::Shear {
                let col = match i {
                    6 => vec![(6, 1.0), (2, c), (4, s)],
                    7 => vec![(7, 1.0), (2, -s), (4, c)],
                    _ => vec![(i, 1.0)],
                };
                shear_cols.push(col);
            } else {
                masters.push(i);
                master_cols.push(vec![(i, 1.0)]);
            }
        }
        (master_cols, shear_cols, masters)
    }

    /// Full (unreduced) matrices K, M, G at collective `pitch` and Ω/Ω_ref = `omega_ratio`.
    pub(crate) fn full_matrices(
        &self,
        pitch: f64,
        omega_ratio: f64,
    ) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let n = self.n_full();
        let mut k = DMatrix::zeros(n, n);
        let mut m = DMatrix::zeros(n, n);
        let mut g = DMatrix::zeros(n, n);
        let gauss = super::element::gauss_legendre(self.gauss_points);
        let w2 = omega_ratio * omega_ratio;
        for (e, geo) in self.geometries(pitch).iter().enumerate() {
            let em = element_matrices(&self.elements[e].props, geo, &gauss);
            let map: Vec<usize> = (0..NDOF).map(|a| Self::global_dof(e, a)).collect();
            for a in 0..NDOF {
                for b in 0..NDOF {
                    let (i, j) = (map[a], map[b]);
                    k[(i, j)] += em.k_elastic[(a, b)] + w2 * em.k_rotation[(a, b)];
                    m[(i, j)] += em.m[(a, b)];
                    g[(i, j)] += omega_ratio * em.g[(a, b)];
                }
            }
        }
        (k, m, g)
    }

    /// Reduced K, M, G at collective `pitch` (rad; the built-in twist is added) and
    /// Ω/Ω_ref = `omega_ratio` (rotation stiffness × ratio², Coriolis × ratio, §3.6).
    pub fn assemble(&self, pitch: f64, omega_ratio: f64) -> Result<Assembled, BladeError> {
        if !pitch.is_finite() {
            return Err(BladeError::invalid("pitch", "must be finite"));
        }
        if !(omega_ratio.is_finite() && omega_ratio >= 0.0) {
            return Err(BladeError::invalid(
                "omega_ratio",
                "must be non-negative and finite",
            ));
        }
        let (kf, mf, gf) = self.full_matrices(pitch, omega_ratio);
        let theta_root = pitch + self.builtin_pitch[0];
        let (master_cols, shear_cols, masters) = self.bc_columns(theta_root);
        let nm = master_cols.len();
        let nl = shear_cols.len();
        let cols: Vec<Vec<(usize, f64)>> = master_cols
            .iter()
            .chain(shear_cols.iter())
            .cloned()
            .collect();
        let k1 = congruence(&kf, &cols);
        let m1 = congruence(&mf, &cols);
        let g1 = congruence(&gf, &cols);
        let part = |a: &DMatrix<f64>| {
            (
                a.view((0, 0), (nm, nm)).into_owned(),
                a.view((0, nm), (nm, nl)).into_owned(),
                a.view((nm, 0), (nl, nm)).into_owned(),
                a.view((nm, nm), (nl, nl)).into_owned(),
            )
        };
        let (kmm, kml, klm, kll) = part(&k1);
        let chol = Cholesky::new(kll).ok_or_else(|| BladeError::NotPositiveDefinite {
            what: "shear block K_ll".into(),
        })?;
        let x = -chol.solve(&klm);
        let mut k = kmm + &kml * &x;
        k = (&k + k.transpose()) * 0.5;
        let (mmm, mml, mlm, mll) = part(&m1);
        let m_lx = &mlm + &mll * &x;
        let mut m = &mmm + &mml * &x + x.transpose() * &m_lx;
        m = (&m + m.transpose()) * 0.5;
        let (gmm, gml, glm, gll) = part(&g1);
        let g_lx = glm + gll * &x;
        let g = gmm + &gml * &x + x.transpose() * &g_lx;

        let n_full = self.n_full();
        let mut r = DMatrix::zeros(n_full, nm);
        for (j, col) in master_cols.iter().enumerate() {
            for &(i, t) in col {
                r[(i, j)] += t;
            }
        }
        for (l, col) in shear_cols.iter().enumerate() {
            for &(i, t) in col {
                for j in 0..nm {
                    r[(i, j)] += t * x[(l, j)];
                }
            }
        }
        Ok(Assembled {
            k,
            m,
            g,
            recovery: r,
            masters,
            pitch,
            omega_ratio,
            m_full: mf,
            cond: Condensation {
                shear_cols,
                k_ll: chol,
                m_lx,
                g_lx,
            },
        })
    }
}
