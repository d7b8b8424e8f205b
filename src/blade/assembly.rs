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
//!
//! Steps 1 and 2 are fused: each element matrix is scattered straight into the level-1 DOF set
//! (`T₁ᵀ A T₁ = Σ_e T₁ᵀ A_e T₁`), so the full matrices are never formed. In step 3 only the two
//! root shear DOFs carry mass and Coriolis terms, so `M_r` and `G_r` are rank-2 updates of
//! `M_mm`, `G_mm`; `K_r` and X use faer's triangular solves and product.

use super::element::{element_matrices, gauss_legendre, EMat, ElementGeometry, NDOF};
use super::error::BladeError;
use super::model::BladeModel;
use faer::linalg::{matmul, triangular_solve};
use faer::{Accum, MatRef, Par};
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
    /// Element mass matrices (local DOFs, root to tip), whose assembly is the full mass matrix:
    /// the energy fractions of [`super::modes`] are summed element by element.
    pub(crate) element_mass: Vec<EMat>,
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

/// The row of T₁ of one full DOF: the level-1 DOFs (masters first, then shear) it is made of.
/// At most two: the root slopes v₁′, w₁′ are combinations of both root shear strains; the
/// clamped DOFs have none.
#[derive(Debug, Clone, Copy, Default)]
struct Image {
    len: usize,
    to: [(usize, f64); 2],
}

impl Image {
    fn push(&mut self, p: usize, t: f64) {
        self.to[self.len] = (p, t);
        self.len += 1;
    }
    fn entries(&self) -> &[(usize, f64)] {
        &self.to[..self.len]
    }
}

/// Step 3 for a level-1 matrix A (n_m + n_l square, masters first) whose shear rows and columns
/// vanish outside `live`: `A_lx = A_lm + A_ll X` (zero rows outside `live`) and
/// `A_mm + A_ml X + Xᵀ A_lx`. For M and G only the two root shear DOFs are live (the others are
/// massless and carry no Coriolis terms), so the products are rank-2 updates.
fn condense_live(
    a1: &DMatrix<f64>,
    nm: usize,
    x: &DMatrix<f64>,
    live: &[usize],
) -> (DMatrix<f64>, DMatrix<f64>) {
    let n1 = a1.nrows();
    let nl = x.nrows();
    let mut a_lx = DMatrix::zeros(nl, nm);
    let mut r = a1.view((0, 0), (nm, nm)).into_owned();
    for &l in live {
        let x_l: Vec<f64> = x.row(l).iter().copied().collect();
        let alx_l: Vec<f64> = (0..nm)
            .map(|j| {
                let mut v = a1[(nm + l, j)];
                for &k in live {
                    v += a1[(nm + l, nm + k)] * x[(k, j)];
                }
                v
            })
            .collect();
        for (j, v) in alx_l.iter().enumerate() {
            a_lx[(l, j)] = *v;
        }
        // A_ml[:, l] (column n_m + l of A, rows 0..n_m).
        let a_ml = &a1.as_slice()[(nm + l) * n1..(nm + l) * n1 + nm];
        for (j, rc) in r.as_mut_slice().chunks_exact_mut(nm).enumerate() {
            let (xlj, alj) = (x_l[j], alx_l[j]);
            for ((ri, ai), xi) in rc.iter_mut().zip(a_ml).zip(&x_l) {
                *ri += ai * xlj + xi * alj;
            }
        }
    }
    (r, a_lx)
}

/// `a1 += T₁ᵀ A_e T₁` for one element matrix, local DOF a having the level-1 image `img[a]`.
fn scatter(a1: &mut DMatrix<f64>, ae: &EMat, img: &[Image; NDOF]) {
    let n1 = a1.nrows();
    let s = a1.as_mut_slice();
    for (b, ib) in img.iter().enumerate() {
        for &(q, tq) in ib.entries() {
            let col = &mut s[q * n1..(q + 1) * n1];
            for (a, ia) in img.iter().enumerate() {
                let v = ae[(a, b)];
                if v == 0.0 {
                    continue;
                }
                for &(p, tp) in ia.entries() {
                    col[p] += tp * v * tq;
                }
            }
        }
    }
}

/// `(A + Aᵀ)/2` in place.
fn symmetrize(a: &mut DMatrix<f64>) {
    let n = a.nrows();
    for j in 0..n {
        for i in j + 1..n {
            let v = 0.5 * (a[(i, j)] + a[(j, i)]);
            a[(i, j)] = v;
            a[(j, i)] = v;
        }
    }
}

/// Shear DOFs l (level-1 index n_m + l) with a non-zero entry in their row or column of `a1`.
fn live_shear(a1: &DMatrix<f64>, nm: usize) -> Vec<usize> {
    let n1 = a1.nrows();
    (0..n1 - nm)
        .filter(|&l| (0..n1).any(|j| a1[(nm + l, j)] != 0.0 || a1[(j, nm + l)] != 0.0))
        .collect()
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

    /// The level-1 DOFs for root pitch θ_root: the masters (full indices; their columns of T₁
    /// are unit vectors) and the columns of T₁ of the shear DOFs.
    pub(crate) fn bc_columns(&self, theta_root: f64) -> (Vec<usize>, Vec<SparseCol>) {
        let n_full = self.n_full();
        let (s, c) = theta_root.sin_cos();
        let mut masters = Vec::with_capacity(n_full);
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
            }
        }
        (masters, shear_cols)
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
        let theta_root = pitch + self.builtin_pitch[0];
        let (masters, shear_cols) = self.bc_columns(theta_root);
        let nm = masters.len();
        let nl = shear_cols.len();
        let n1 = nm + nl;
        let n_full = self.n_full();
        let mut image = vec![Image::default(); n_full];
        for (p, &i) in masters.iter().enumerate() {
            image[i].push(p, 1.0);
        }
        for (l, col) in shear_cols.iter().enumerate() {
            for &(i, t) in col {
                image[i].push(nm + l, t);
            }
        }

        let mut k1 = DMatrix::zeros(n1, n1);
        let mut m1 = DMatrix::zeros(n1, n1);
        let mut g1 = DMatrix::zeros(n1, n1);
        let gauss = gauss_legendre(self.gauss_points);
        let w2 = omega_ratio * omega_ratio;
        let mut element_mass = Vec::with_capacity(self.elements.len());
        for (e, geo) in self.geometries(pitch).iter().enumerate() {
            let em = element_matrices(&self.elements[e].props, geo, &gauss);
            let img: [Image; NDOF] = std::array::from_fn(|a| image[Self::global_dof(e, a)]);
            scatter(&mut k1, &(em.k_elastic + em.k_rotation * w2), &img);
            scatter(&mut m1, &em.m, &img);
            scatter(&mut g1, &(em.g * omega_ratio), &img);
            element_mass.push(em.m);
        }

        crate::linalg::sequential();
        let chol = Cholesky::new(k1.view((nm, nm), (nl, nl)).into_owned()).ok_or_else(|| {
            BladeError::NotPositiveDefinite {
                what: "shear block K_ll".into(),
            }
        })?;
        // −X = K_ll⁻¹ K_lm by faer's triangular solves with the factor L of `chol`.
        let l = chol.l();
        let lf = MatRef::from_column_major_slice(l.as_slice(), nl, nl);
        let k1f = MatRef::from_column_major_slice(k1.as_slice(), n1, n1);
        let mut neg_x = k1f.submatrix(nm, 0, nl, nm).to_owned();
        triangular_solve::solve_lower_triangular_in_place(lf, neg_x.as_mut(), Par::Seq);
        triangular_solve::solve_upper_triangular_in_place(lf.transpose(), neg_x.as_mut(), Par::Seq);
        let x = DMatrix::from_fn(nl, nm, |i, j| -neg_x[(i, j)]);
        // K_r = K_mm + K_ml X = K_mm − K_ml (−X).
        let mut kf = k1f.submatrix(0, 0, nm, nm).to_owned();
        matmul::matmul(
            kf.as_mut(),
            Accum::Add,
            k1f.submatrix(0, nm, nm, nl),
            neg_x.as_ref(),
            -1.0,
            Par::Seq,
        );
        let mut k = DMatrix::from_fn(nm, nm, |i, j| kf[(i, j)]);
        symmetrize(&mut k);
        let (mut m, m_lx) = condense_live(&m1, nm, &x, &live_shear(&m1, nm));
        symmetrize(&mut m);
        let (g, g_lx) = condense_live(&g1, nm, &x, &live_shear(&g1, nm));

        let mut r = DMatrix::zeros(n_full, nm);
        for (j, &i) in masters.iter().enumerate() {
            r[(i, j)] += 1.0;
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
            element_mass,
            cond: Condensation {
                shear_cols,
                k_ll: chol,
                m_lx,
                g_lx,
            },
        })
    }
}
