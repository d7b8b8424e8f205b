//! The 19-DOF shear-flexible rotating beam element (PHYSICS.md §3.1–§3.4).
//!
//! Local DOF order (ξ ∈ [0, 1], element length ℓ, all nondimensional, §0.2):
//!
//! | index | DOF | interpolation |
//! |---|---|---|
//! | 0..4 | u₁ u₂ u₃ u₄ | cubic Lagrange at ξ = 0, ⅓, ⅔, 1 |
//! | 4..8 | v₁ v₁′ v₂ v₂′ | cubic Hermite |
//! | 8..12 | w₁ w₁′ w₂ w₂′ | cubic Hermite |
//! | 12..15 | φ₁ φ_mid φ₂ | quadratic Lagrange at ξ = 0, ½, 1 |
//! | 15..17 | γη₁ γη₂ | linear |
//! | 17..19 | γζ₁ γζ₂ | linear |
//!
//! Elastic stiffness `K_e = ∫ Bᵀ K_sec B dx` with the full 6×6 section matrix and the strains of
//! §3.2 (with twist, θ and θ′ evaluated at the Gauss points):
//!
//! ```text
//! e = [u′, γη, γζ, φ′, (w″cosθ − v″sinθ) − γζ′ − θ′γη, (v″cosθ + w″sinθ) − γη′ + θ′γζ]
//! ```
//!
//! Rotation terms (Option B, explicit tension, §3.3), multiplied by (Ω/Ω_ref)²:
//! `T(N_v′ᵀN_v′ + N_w′ᵀN_w′) − m(N_vᵀN_v + N_uᵀN_u) + m(k_m2² − k_m1²)cos2θ N_φᵀN_φ` plus the
//! e_g centrifugal pairs of §3.3. Coriolis `G = ∫ 2m(Ω/Ω_ref)(N_vᵀN_u − N_uᵀN_v)`, kept apart.
//! Mass (§3.4): `m(N_uᵀN_u + N_vᵀN_v + N_wᵀN_w) + m k_m² N_φᵀN_φ` with the e_g couplings;
//! rotary inertia of bending is omitted (negligible, §3.4).

use nalgebra::{Matrix6, SMatrix, SVector};

/// Number of DOFs of one element.
pub const NDOF: usize = 19;
/// Element square matrix.
pub type EMat = SMatrix<f64, NDOF, NDOF>;
/// Element vector (a row of an interpolation matrix, stored as a column).
pub type EVec = SVector<f64, NDOF>;

/// Local indices of the field DOFs.
pub const U: [usize; 4] = [0, 1, 2, 3];
pub const V: [usize; 4] = [4, 5, 6, 7];
pub const W: [usize; 4] = [8, 9, 10, 11];
pub const PHI: [usize; 3] = [12, 13, 14];
pub const GETA: [usize; 2] = [15, 16];
pub const GZETA: [usize; 2] = [17, 18];

/// Nondimensional section properties of one element (§0.2): stiffness in the ordering of §0.4,
/// mass per length m/m₀, mass-centre offset e_g/R ahead of the EA, radii of gyration k_m1/R
/// (about the chord line) and k_m2/R (about the normal), and built-in twist rate dθ/dx̄ (rad).
#[derive(Debug, Clone, PartialEq)]
pub struct SectionProps {
    pub stiffness: Matrix6<f64>,
    pub mass: f64,
    pub cg_offset: f64,
    pub km1: f64,
    pub km2: f64,
    pub twist_rate: f64,
}

/// Everything the element integrals need besides the section properties.
#[derive(Debug, Clone, Copy)]
pub struct ElementGeometry {
    /// Inboard end, measured from the rotation axis.
    pub x0: f64,
    pub length: f64,
    /// Pitch at the inboard end (collective + built-in twist there), rad.
    pub theta0: f64,
    /// Centrifugal tension at the outboard end, T(x0 + ℓ) = ∫ m s ds over the blade outboard.
    pub tension_outboard: f64,
}

/// Interpolation rows of every field at one point, as 19-vectors (x-derivatives).
#[derive(Debug, Clone)]
pub struct FieldRows {
    pub u: EVec,
    pub u_x: EVec,
    pub v: EVec,
    pub v_x: EVec,
    pub v_xx: EVec,
    pub w: EVec,
    pub w_x: EVec,
    pub w_xx: EVec,
    pub phi: EVec,
    pub phi_x: EVec,
    pub geta: EVec,
    pub geta_x: EVec,
    pub gzeta: EVec,
    pub gzeta_x: EVec,
}

/// Lagrange polynomials through `nodes` and their ξ-derivatives at ξ.
fn lagrange<const N: usize>(nodes: [f64; N], xi: f64) -> ([f64; N], [f64; N]) {
    let mut val = [0.0; N];
    let mut der = [0.0; N];
    for i in 0..N {
        let mut p = 1.0;
        let mut dp = 0.0;
        for j in 0..N {
            if j == i {
                continue;
            }
            let den = nodes[i] - nodes[j];
            // product rule: d(p·f) = dp·f + p·df
            dp = dp * (xi - nodes[j]) / den + p / den;
            p *= (xi - nodes[j]) / den;
        }
        val[i] = p;
        der[i] = dp;
    }
    (val, der)
}

/// Shape-function rows at local coordinate ξ for an element of length ℓ (§3.1).
pub fn field_rows(xi: f64, l: f64) -> FieldRows {
    let z = EVec::zeros();
    let mut r = FieldRows {
        u: z,
        u_x: z,
        v: z,
        v_x: z,
        v_xx: z,
        w: z,
        w_x: z,
        w_xx: z,
        phi: z,
        phi_x: z,
        geta: z,
        geta_x: z,
        gzeta: z,
        gzeta_x: z,
    };
    let (lu, dlu) = lagrange([0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0], xi);
    for k in 0..4 {
        r.u[U[k]] = lu[k];
        r.u_x[U[k]] = dlu[k] / l;
    }
    let (x2, x3) = (xi * xi, xi * xi * xi);
    let h = [
        1.0 - 3.0 * x2 + 2.0 * x3,
        l * (xi - 2.0 * x2 + x3),
        3.0 * x2 - 2.0 * x3,
        l * (x3 - x2),
    ];
    let dh = [
        (-6.0 * xi + 6.0 * x2) / l,
        1.0 - 4.0 * xi + 3.0 * x2,
        (6.0 * xi - 6.0 * x2) / l,
        -2.0 * xi + 3.0 * x2,
    ];
    let ddh = [
        (-6.0 + 12.0 * xi) / (l * l),
        (-4.0 + 6.0 * xi) / l,
        (6.0 - 12.0 * xi) / (l * l),
        (-2.0 + 6.0 * xi) / l,
    ];
    for k in 0..4 {
        r.v[V[k]] = h[k];
        r.v_x[V[k]] = dh[k];
        r.v_xx[V[k]] = ddh[k];
        r.w[W[k]] = h[k];
        r.w_x[W[k]] = dh[k];
        r.w_xx[W[k]] = ddh[k];
    }
    let (lp, dlp) = lagrange([0.0, 0.5, 1.0], xi);
    for k in 0..3 {
        r.phi[PHI[k]] = lp[k];
        r.phi_x[PHI[k]] = dlp[k] / l;
    }
    let g = [1.0 - xi, xi];
    for k in 0..2 {
        r.geta[GETA[k]] = g[k];
        r.gzeta[GZETA[k]] = g[k];
        let d = if k == 0 { -1.0 / l } else { 1.0 / l };
        r.geta_x[GETA[k]] = d;
        r.gzeta_x[GZETA[k]] = d;
    }
    r
}

/// Strain–displacement matrix B (6×19) of §3.2 at pitch θ and twist rate θ′.
pub fn strain_matrix(f: &FieldRows, theta: f64, theta_x: f64) -> SMatrix<f64, 6, NDOF> {
    let (s, c) = theta.sin_cos();
    let rows = [
        f.u_x,
        f.geta,
        f.gzeta,
        f.phi_x,
        f.w_xx * c - f.v_xx * s - f.gzeta_x - f.geta * theta_x,
        f.v_xx * c + f.w_xx * s - f.geta_x + f.gzeta * theta_x,
    ];
    let mut b = SMatrix::<f64, 6, NDOF>::zeros();
    for (i, row) in rows.iter().enumerate() {
        b.set_row(i, &row.transpose());
    }
    b
}

/// Gauss–Legendre points and weights on [0, 1] (Newton on P_n; n ≥ 1).
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let n = n.max(1);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        // Tricomi's initial guess for the i-th root of P_n on [-1, 1].
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            let p = if n == 1 { x } else { p1 };
            let pm1 = if n == 1 { 1.0 } else { p0 };
            dp = n as f64 * (x * p - pm1) / (x * x - 1.0);
            let dx = p / dp;
            x -= dx;
            if dx.abs() < 1e-15 {
                break;
            }
        }
        if n == 1 {
            dp = 1.0;
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        out.push(((1.0 - x) / 2.0, w / 2.0));
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

/// Element matrices: elastic stiffness, rotation stiffness (at Ω = Ω_ref), mass, and Coriolis
/// (at Ω = Ω_ref, skew).
#[derive(Debug, Clone)]
pub struct ElementMatrices {
    pub k_elastic: EMat,
    pub k_rotation: EMat,
    pub m: EMat,
    pub g: EMat,
}

/// `acc[ia, ib] += c · a[ia] b[ib]ᵀ`: the outer product of two interpolation rows whose nonzero
/// entries lie in the index sets `ia` and `ib` (a field's local DOFs, e.g. [`U`]), so that only
/// the non-zero block is touched.
#[inline(always)]
fn add_outer(acc: &mut EMat, a: &EVec, ia: &[usize], b: &EVec, ib: &[usize], c: f64) {
    for &j in ib {
        let cb = c * b[j];
        for &i in ia {
            acc[(i, j)] += a[i] * cb;
        }
    }
}

/// `acc += c (a bᵀ + b aᵀ)` for rows supported on `ia` and `ib` (see [`add_outer`]).
#[inline(always)]
fn add_sym(acc: &mut EMat, a: &EVec, ia: &[usize], b: &EVec, ib: &[usize], c: f64) {
    add_outer(acc, a, ia, b, ib, c);
    add_outer(acc, b, ib, a, ia, c);
}

/// `acc += dx · Bᵀ K B` using the sparsity of B (at most three non-zero rows per column).
#[inline(always)]
fn add_btkb(acc: &mut EMat, b: &SMatrix<f64, 6, NDOF>, k: &Matrix6<f64>, dx: f64) {
    let kb = k * b;
    for i in 0..NDOF {
        for r in 0..6 {
            let bri = b[(r, i)];
            if bri == 0.0 {
                continue;
            }
            let c = bri * dx;
            for j in 0..NDOF {
                acc[(i, j)] += c * kb[(r, j)];
            }
        }
    }
}

/// The quadrature of `∫ Bᵀ K_sec B dx` over one element: the weight w·L and the strain matrix
/// B (with the local pitch θ₀ + θ′ξL) at each Gauss point.
pub fn strain_quadrature<'a>(
    geo: &'a ElementGeometry,
    twist_rate: f64,
    gauss: &'a [(f64, f64)],
) -> impl Iterator<Item = (f64, SMatrix<f64, 6, NDOF>)> + 'a {
    gauss.iter().map(move |&(xi, wt)| {
        let f = field_rows(xi, geo.length);
        let theta = geo.theta0 + twist_rate * xi * geo.length;
        (wt * geo.length, strain_matrix(&f, theta, twist_rate))
    })
}

/// Elastic stiffness alone, `∫ Bᵀ K_sec B dx`, for any 6×6 matrix (also a derivative dK_sec,
/// since the integral is linear in K_sec).
pub fn elastic_stiffness(
    k_sec: &Matrix6<f64>,
    geo: &ElementGeometry,
    twist_rate: f64,
    gauss: &[(f64, f64)],
) -> EMat {
    let mut k = EMat::zeros();
    for (dx, b) in strain_quadrature(geo, twist_rate, gauss) {
        add_btkb(&mut k, &b, k_sec, dx);
    }
    k
}

/// All element matrices of §3.2–§3.4 for one element. The inertial and centrifugal terms are
/// outer products of interpolation rows, accumulated only over each field's local DOFs.
pub fn element_matrices(
    p: &SectionProps,
    geo: &ElementGeometry,
    gauss: &[(f64, f64)],
) -> ElementMatrices {
    let l = geo.length;
    let x1 = geo.x0 + l;
    let mut k_el = EMat::zeros();
    let mut k_rot = EMat::zeros();
    let mut m = EMat::zeros();
    let mut g = EMat::zeros();
    let m0 = p.mass;
    let eg = p.cg_offset;
    let km_sq = p.km1 * p.km1 + p.km2 * p.km2;
    for &(xi, wt) in gauss {
        let f = field_rows(xi, l);
        let x = geo.x0 + xi * l;
        let theta = geo.theta0 + p.twist_rate * xi * l;
        let (s, c) = theta.sin_cos();
        let dx = wt * l;
        let b = strain_matrix(&f, theta, p.twist_rate);
        add_btkb(&mut k_el, &b, &p.stiffness, dx);

        // Centrifugal tension T(x) = ∫ₓ¹ m s ds, exact for m uniform over the element.
        let tension = geo.tension_outboard + m0 * (x1 * x1 - x * x) / 2.0;
        add_outer(&mut k_rot, &f.v_x, &V, &f.v_x, &V, tension * dx);
        add_outer(&mut k_rot, &f.w_x, &W, &f.w_x, &W, tension * dx);
        add_outer(&mut k_rot, &f.v, &V, &f.v, &V, -m0 * dx);
        add_outer(&mut k_rot, &f.u, &U, &f.u, &U, -m0 * dx);
        let propeller = m0 * (p.km2 * p.km2 - p.km1 * p.km1) * (2.0 * theta).cos();
        add_outer(&mut k_rot, &f.phi, &PHI, &f.phi, &PHI, propeller * dx);
        if eg != 0.0 {
            let me = m0 * eg * dx;
            add_sym(&mut k_rot, &f.w_x, &W, &f.phi, &PHI, me * x * c);
            add_sym(&mut k_rot, &f.v_x, &V, &f.phi, &PHI, -me * x * s);
            add_sym(&mut k_rot, &f.v, &V, &f.phi, &PHI, me * s);
            add_sym(&mut k_rot, &f.u, &U, &f.v_x, &V, me * c);
            add_sym(&mut k_rot, &f.u, &U, &f.w_x, &W, me * s);
        }

        add_outer(&mut m, &f.u, &U, &f.u, &U, m0 * dx);
        add_outer(&mut m, &f.v, &V, &f.v, &V, m0 * dx);
        add_outer(&mut m, &f.w, &W, &f.w, &W, m0 * dx);
        add_outer(&mut m, &f.phi, &PHI, &f.phi, &PHI, m0 * km_sq * dx);
        if eg != 0.0 {
            add_sym(&mut m, &f.w, &W, &f.phi, &PHI, m0 * eg * c * dx);
            add_sym(&mut m, &f.v, &V, &f.phi, &PHI, -m0 * eg * s * dx);
        }
        // Coriolis 2m(N_vᵀN_u − N_uᵀN_v): the V×U block and its exact negative transpose.
        for &j in &U {
            let cu = 2.0 * m0 * dx * f.u[j];
            for &i in &V {
                let gij = f.v[i] * cu;
                g[(i, j)] += gij;
                g[(j, i)] -= gij;
            }
        }
    }
    ElementMatrices {
        k_elastic: k_el,
        k_rotation: k_rot,
        m,
        g,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_integrates_polynomials_exactly() {
        // Closed form: ∫₀¹ ξ^k dξ = 1/(k+1); n points are exact to degree 2n−1 (tol 1e-14).
        for n in 1..=8 {
            let g = gauss_legendre(n);
            for k in 0..(2 * n) {
                let s: f64 = g.iter().map(|(x, w)| w * x.powi(k as i32)).sum();
                assert!(
                    (s - 1.0 / (k as f64 + 1.0)).abs() < 1e-14,
                    "n={n} k={k} s={s}"
                );
            }
        }
    }

    #[test]
    fn shape_functions_interpolate_nodes() {
        // Kronecker property of the Lagrange sets and Hermite end values (exact, tol 1e-14).
        let l = 0.3;
        let a = field_rows(0.0, l);
        let b = field_rows(1.0, l);
        assert!((a.u[0] - 1.0).abs() < 1e-14 && (b.u[3] - 1.0).abs() < 1e-14);
        let m = field_rows(1.0 / 3.0, l);
        assert!((m.u[1] - 1.0).abs() < 1e-14 && m.u[0].abs() < 1e-14);
        assert!((a.v_x[5] - 1.0).abs() < 1e-14 && (b.w_x[11] - 1.0).abs() < 1e-14);
        let h = field_rows(0.5, l);
        assert!((h.phi[13] - 1.0).abs() < 1e-14);
        // Partition of unity and exact linear reproduction of u′ (u = x → u′ = 1).
        let f = field_rows(0.37, l);
        let nodes = [0.0, l / 3.0, 2.0 * l / 3.0, l];
        let up: f64 = (0..4).map(|k| f.u_x[k] * nodes[k]).sum();
        assert!((up - 1.0).abs() < 1e-13);
    }
}

#[cfg(test)]
mod t3_4 {
    use super::*;
    use nalgebra::Vector6;

    fn coupled() -> SectionProps {
        // A1-like full coupling (PHYSICS.md §11.5) plus K14, K25, K36, K46 so every term is live.
        let mut k = Matrix6::from_diagonal(&Vector6::new(
            377.2, 50.33, 25.77, 3.791e-3, 8.075e-3, 2.225e-2,
        ));
        for (i, j, v) in [
            (0, 1, -33.6),
            (0, 2, 5.0),
            (0, 3, 0.1),
            (1, 4, 0.05),
            (2, 5, 0.05),
            (3, 4, -1.265e-3),
            (3, 5, 4e-4),
        ] {
            k[(i, j)] = v;
            k[(j, i)] = v;
        }
        SectionProps {
            stiffness: k,
            mass: 1.0,
            cg_offset: 0.01,
            km1: 0.005,
            km2: 0.02,
            twist_rate: 0.0,
        }
    }

    fn geo() -> ElementGeometry {
        ElementGeometry {
            x0: 0.2,
            length: 0.2,
            theta0: 0.1,
            tension_outboard: 0.3,
        }
    }

    /// T3.4 (PHYSICS.md §3.8): K_e symmetric; unconstrained and non-rotating it has exactly 6
    /// zero-energy modes (3 translations, 3 rotations). Rank test on the eigenvalues of the
    /// diagonally scaled K_e: zero ⇔ < 1e-10 of the largest (the next is O(1e-4) or more).
    #[test]
    fn symmetric_with_six_rigid_modes() {
        let p = coupled();
        let em = element_matrices(&p, &geo(), &gauss_legendre(6));
        let k = em.k_elastic;
        assert!((k - k.transpose()).amax() <= 1e-12 * k.amax());
        assert!((em.m - em.m.transpose()).amax() <= 1e-14 * em.m.amax());
        assert!((em.g + em.g.transpose()).amax() == 0.0);
        let d = EVec::from_fn(|i, _| 1.0 / k[(i, i)].sqrt());
        let ks = EMat::from_fn(|i, j| k[(i, j)] * d[i] * d[j]);
        let ev = ks.symmetric_eigenvalues();
        let max = ev.amax();
        let zeros = ev.iter().filter(|v| v.abs() < 1e-10 * max).count();
        assert_eq!(zeros, 6, "eigenvalues {ev:?}");
        let next = ev
            .iter()
            .filter(|v| v.abs() >= 1e-10 * max)
            .fold(f64::INFINITY, |a, v| a.min(v.abs()));
        assert!(next > 1e-6 * max);
    }

    /// With K14 = K45 = K46 = 0 (and K12 … K36 zero) the element reduces exactly to the uncoupled
    /// one: torsion DOFs have zero stiffness coupling with v, w, u (exact zeros, θ = 0).
    #[test]
    fn uncoupled_section_decouples_torsion() {
        let mut p = coupled();
        p.stiffness =
            Matrix6::from_diagonal(&Vector6::new(377.2, 50.33, 25.77, 3.8e-3, 8e-3, 2.2e-2));
        let mut g = geo();
        g.theta0 = 0.0;
        let k = elastic_stiffness(&p.stiffness, &g, 0.0, &gauss_legendre(6));
        for &a in &PHI {
            for b in U.iter().chain(V.iter()).chain(W.iter()) {
                assert_eq!(k[(a, *b)], 0.0);
            }
        }
        // and the coupled matrix does couple them (a test of the test)
        let kc = elastic_stiffness(&coupled().stiffness, &g, 0.0, &gauss_legendre(6));
        assert!(kc[(PHI[0], W[1])].abs() > 0.0);
    }
}
