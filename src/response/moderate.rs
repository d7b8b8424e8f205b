//! Moderate-deflection (Hodges–Dowell) terms of the modal equations (PHYSICS.md §3.7, §3.3
//! Option A, in its elastic-axial-variable form).
//!
//! The linear model ([`super::rotor`]) is Option B: K̄(θ_c) holds the linear structure at the
//! control pitch and the centrifugal tension T₀ = ∫ m x dx. With
//! `settings.structure = "moderate_deflection"` [PROJECT CHOICE] the modal force gains, at each
//! span point (weight w, section pitch θ = θ_c + θ_b), the second-order terms of the two
//! sources §3.7 names:
//!
//! **Bending with the elastic twist inside the curvatures.** θ₁ = θ + φ in e5, e6 of §0.4, so
//! U_e = ∫ ½ eᵀ K_sec e gains, to third order in the deflections, ΔU = φ (−M_f κ_b + M_l κ_a) with
//!
//! ```text
//! κ_a = w″cosθ − v″sinθ,   κ_b = v″cosθ + w″sinθ       (the linear curvatures' bending parts)
//! M_f = K_sec[5,:] e_lin,  M_l = K_sec[6,:] e_lin       (linear moment resultants, shear included)
//! F −= w ∇_p ΔU                                         (exact gradient; ∇²ΔU for the tangent)
//! ```
//!
//! ∂ΔU/∂φ = −(M_f κ_b − M_l κ_a) ≈ −(EI_f − EI_l) κ_f κ_l is the classical bending–torsion
//! coupling moment of HD74; the other parts of ∇ΔU are its flap and lag counterparts.
//!
//! **Axial loads acting through the total axial displacement** u = u_e + u_fs,
//! u_fs = −½ pᵀA(x)p ([`crate::blade::moderate`]), δu = δu_e − (A p)ᵀδp:
//!
//! ```text
//! F += w [ −(p_x + 2m v̇) A p        tension of the axial aerodynamic and Coriolis loads
//!          + 2m (pᵀA ṗ) S_vᵀ          lag Coriolis load −2m u̇_fs (the flap–lag Coriolis coupling)
//!          + m u_fs S_uᵀ ]            centrifugal load on the foreshortening, axial equation
//! ```
//!
//! The tension of the centrifugal load m x is K̄'s T₀ already, and its virtual work on δu_e is
//! the linear load; these two are not added again (§3.3: include them once). The Coriolis pair
//! is gyroscopic: ṗᵀ(−2m v̇ A p + 2m (pᵀAṗ) S_vᵀ) = 0 exactly, as the test checks.
//!
//! Ordering (deflections ε, u_e ε²): terms of the equations up to second order are kept. The
//! third-order tension parts m(u_e + u_fs) and −m ü, the fourth-order ½ΔeᵀK_secΔe, the φ′γ parts
//! of θ₁′γ and the trapeze term are dropped (§3.7 calls the last two optional, each below about
//! 1 %). The hub loads' force summation ([`crate::loads::force_summation`]) takes u_fs, u̇_fs
//! and ü_fs into the section position and acceleration.

use crate::scalar::Scalar;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::rotor::row;

/// Which structural model the response uses (§3.3, §3.7) [PROJECT CHOICE].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StructuralModel {
    /// Option B: linear structure with the explicit centrifugal tension.
    Linear,
    /// Option A: the linear structure plus the second-order terms of the module docs (the
    /// default: the paper's UMARC-type analysis has them, and with them the θ₁ sweeps follow
    /// the paper's Figs 6–8 and 10 under one reading of the coupling signs,
    /// docs/forward_flight.md).
    #[default]
    ModerateDeflection,
}

/// The design-dependent data of the moderate-deflection terms at one span point.
#[derive(Debug, Clone)]
pub struct ModeratePoint<T: Scalar = f64> {
    /// Pitch-free parts of the moment resultants per modal coordinate (2 × n):
    /// rows K_sec[5,:]·E₀Φ and K_sec[6,:]·E₀Φ ([`crate::blade::BladeModel::pitch_free_strains_of`]).
    pub moment_shapes: DMatrix<T>,
    /// (K55, K56, K66), the bending block of K_sec at the point.
    pub bending: [T; 3],
    /// The foreshortening matrix A(x) in modal coordinates (n × n, symmetric).
    pub foreshortening: DMatrix<T>,
}

/// The foreshortening of one point at one state, for the force summation.
#[derive(Debug, Clone)]
pub struct Foreshortening<T: Scalar = f64> {
    /// u_fs = −½ pᵀA p.
    pub u: T,
    /// u̇_fs = −pᵀA ṗ.
    pub u_dot: T,
    /// ṗᵀA ṗ, so that ü_fs = −(ṗᵀA ṗ + (A p)ᵀ p̈).
    pub pdot_a_pdot: T,
    /// A p.
    pub a_p: DVector<T>,
}

impl<T: Scalar> Foreshortening<T> {
    /// ü_fs for the modal accelerations p̈.
    pub fn u_ddot(&self, pddot: &DVector<T>) -> T {
        -(self.pdot_a_pdot + self.a_p.dot(pddot))
    }
}

/// Reusable n-vectors of one force evaluation (no allocation per span point).
#[derive(Debug, Clone)]
pub struct Workspace<T: Scalar = f64> {
    ka: DVector<T>,
    kb: DVector<T>,
    r5: DVector<T>,
    r6: DVector<T>,
    x: DVector<T>,
    a_p: DVector<T>,
    a_pdot: DVector<T>,
    s_phi: DVector<T>,
    s_v: DVector<T>,
    s_u: DVector<T>,
}

impl<T: Scalar> Workspace<T> {
    /// The buffers of the force alone (x and A p, [`ModeratePoint::add_force`]) for n modes;
    /// the tangent's are left empty.
    pub fn for_force(n: usize) -> Self {
        let mut ws = Self::new(0);
        ws.x = DVector::zeros(n);
        ws.a_p = DVector::zeros(n);
        ws
    }

    /// Buffers for n modes.
    pub fn new(n: usize) -> Self {
        let z = DVector::<T>::zeros(n);
        Self {
            ka: z.clone(),
            kb: z.clone(),
            r5: z.clone(),
            r6: z.clone(),
            x: z.clone(),
            a_p: z.clone(),
            a_pdot: z.clone(),
            s_phi: z.clone(),
            s_v: z.clone(),
            s_u: z,
        }
    }
}

/// The scalars of one point at one state (the vectors are in the [`Workspace`]).
#[derive(Debug, Clone, Copy)]
struct PointScalars<T> {
    phi: T,
    kappa_a: T,
    kappa_b: T,
    m_f: T,
    m_l: T,
    /// h = −M_f κ_b + M_l κ_a, so that ΔU = φ h.
    h: T,
}

/// One span point's inputs: its field matrix (10 × n), mass, weight and section pitch.
#[derive(Debug, Clone, Copy)]
pub struct PointInput<'a, T: Scalar> {
    pub shapes: &'a DMatrix<T>,
    pub mass: f64,
    pub weight: f64,
    /// (sin θ, cos θ) of the section pitch θ = θ_c + θ_b at the point.
    pub sin_cos: (T, T),
}

/// out = A v for the column-major n × n matrix A, column by column (contiguous, vectorizable).
fn mat_vec<T: Scalar>(a: &DMatrix<T>, v: &[T], out: &mut [T]) {
    out.fill(T::zero());
    for (col, &vj) in a.as_slice().chunks_exact(out.len()).zip(v) {
        for (o, &aij) in out.iter_mut().zip(col) {
            *o += aij * vj;
        }
    }
}

/// vᵀ A v without forming A v (A column-major n × n).
fn quadratic_form<T: Scalar>(a: &DMatrix<T>, v: &DVector<T>) -> T {
    let v = v.as_slice();
    let mut acc = T::zero();
    for (col, &vj) in a.as_slice().chunks_exact(v.len()).zip(v) {
        let mut s = T::zero();
        for (&aij, &vi) in col.iter().zip(v) {
            s += aij * vi;
        }
        acc += s * vj;
    }
    acc
}

impl<T: Scalar> ModeratePoint<T> {
    /// The scalars of the point at p, A p into `ws`, and ∇h = X into `ws.x`; with `full` also
    /// A ṗ and the pitch-dependent vectors ka, kb, R5, R6 the tangent needs.
    ///
    /// With R5 = ms₀ + K55 ka + K56 kb, R6 = ms₁ + K56 ka + K66 kb (ms the pitch-free moment
    /// shapes) and ka = c S_w″ − s S_v″, kb = c S_v″ + s S_w″, X = −κ_b R5 − M_f kb + κ_a R6 + M_l ka
    /// is a combination of the four fixed vectors ms₀, ms₁, S_w″, S_v″ with scalar
    /// coefficients, so the force needs only their dot products with p.
    fn prepare(
        &self,
        input: &PointInput<'_, T>,
        p: &DVector<T>,
        pdot: &DVector<T>,
        ws: &mut Workspace<T>,
        full: bool,
    ) -> PointScalars<T> {
        let sh = input.shapes;
        let (s, c) = input.sin_cos;
        let [k55, k56, k66] = self.bending;
        let ms = &self.moment_shapes;
        // One pass over the columns (modes) of the field matrix and the moment shapes for the
        // five dot products with p (contiguous reads instead of checked 2-D indexing).
        let nrows = sh.nrows();
        let (mut v2, mut w2, mut phi, mut m0, mut m1) =
            (T::zero(), T::zero(), T::zero(), T::zero(), T::zero());
        for ((col, mcol), &pj) in sh
            .as_slice()
            .chunks_exact(nrows)
            .zip(ms.as_slice().chunks_exact(2))
            .zip(p.as_slice())
        {
            // One bounds check per column instead of one per read.
            let (col, mcol) = (&col[..row::COUNT], &mcol[..2]);
            v2 += col[row::V_XX] * pj;
            w2 += col[row::W_XX] * pj;
            phi += col[row::PHI] * pj;
            m0 += mcol[0] * pj;
            m1 += mcol[1] * pj;
        }
        let kappa_a = w2 * c - v2 * s;
        let kappa_b = v2 * c + w2 * s;
        let m_f = m0 + kappa_a * k55 + kappa_b * k56;
        let m_l = m1 + kappa_a * k56 + kappa_b * k66;
        // X = α₀ ms₀ + α₁ ms₁ + β_a ka + β_b kb.
        let (alpha0, alpha1) = (-kappa_b, kappa_a);
        let beta_a = -(kappa_b * k55) + kappa_a * k56 + m_l;
        let beta_b = -(kappa_b * k56) + kappa_a * k66 - m_f;
        let (on_w2, on_v2) = (beta_a * c + beta_b * s, beta_b * c - beta_a * s);
        for ((x, col), mcol) in
            ws.x.as_mut_slice()
                .iter_mut()
                .zip(sh.as_slice().chunks_exact(nrows))
                .zip(ms.as_slice().chunks_exact(2))
        {
            let (col, mcol) = (&col[..row::COUNT], &mcol[..2]);
            *x = alpha0 * mcol[0]
                + alpha1 * mcol[1]
                + on_w2 * col[row::W_XX]
                + on_v2 * col[row::V_XX];
        }
        mat_vec(&self.foreshortening, p.as_slice(), ws.a_p.as_mut_slice());
        if full {
            mat_vec(
                &self.foreshortening,
                pdot.as_slice(),
                ws.a_pdot.as_mut_slice(),
            );
            let Workspace {
                ka,
                kb,
                r5,
                r6,
                s_phi,
                s_v,
                s_u,
                ..
            } = ws;
            for (i, (col, mcol)) in sh
                .as_slice()
                .chunks_exact(nrows)
                .zip(ms.as_slice().chunks_exact(2))
                .enumerate()
            {
                let (sv2, sw2) = (col[row::V_XX], col[row::W_XX]);
                let kai = sw2 * c - sv2 * s;
                let kbi = sv2 * c + sw2 * s;
                ka[i] = kai;
                kb[i] = kbi;
                r5[i] = mcol[0] + kai * k55 + kbi * k56;
                r6[i] = mcol[1] + kai * k56 + kbi * k66;
                s_phi[i] = col[row::PHI];
                s_v[i] = col[row::V];
                s_u[i] = col[row::U];
            }
        }
        PointScalars {
            phi,
            kappa_a,
            kappa_b,
            m_f,
            m_l,
            h: -(m_f * kappa_b) + m_l * kappa_a,
        }
    }

    /// out = A p (the foreshortening matrix times p), for the tangents of
    /// [`crate::response::moderate_tensor`].
    pub fn foreshortening_times(&self, p: &[T], out: &mut [T]) {
        mat_vec(&self.foreshortening, p, out);
    }

    /// ΔU = φ h at the point (per unit length), for the energy checks.
    pub fn energy(&self, input: &PointInput<'_, T>, p: &DVector<T>, ws: &mut Workspace<T>) -> T {
        let sc = self.prepare(input, p, p, ws, false);
        sc.phi * sc.h
    }

    /// F += the point's moderate-deflection terms (module docs) at (p, ṗ); `p_x` is the axial
    /// aerodynamic load there. [`Self::foreshortening_of`] then gives this state's
    /// foreshortening for the force summation.
    #[allow(clippy::too_many_arguments)]
    pub fn add_force(
        &self,
        f: &mut DVector<T>,
        input: &PointInput<'_, T>,
        p: &DVector<T>,
        pdot: &DVector<T>,
        v_dot: T,
        p_x: T,
        ws: &mut Workspace<T>,
    ) {
        let sc = self.prepare(input, p, pdot, ws, false);
        self.add_prepared_force(f, input, p, pdot, v_dot, p_x, ws, sc);
    }

    /// The force part, with `ws` holding this point's [`Self::prepare`]d vectors.
    #[allow(clippy::too_many_arguments)]
    fn add_prepared_force(
        &self,
        f: &mut DVector<T>,
        input: &PointInput<'_, T>,
        p: &DVector<T>,
        pdot: &DVector<T>,
        v_dot: T,
        p_x: T,
        ws: &Workspace<T>,
        sc: PointScalars<T>,
    ) {
        let (w, m) = (input.weight, input.mass);
        let sh = input.shapes;
        // A is symmetric: u̇_fs = −pᵀA ṗ = −ṗᵀ(A p).
        let u_fs = p.dot(&ws.a_p) * (-0.5);
        let u_fs_dot = -pdot.dot(&ws.a_p);
        let tension = (p_x + v_dot * (2.0 * m)) * w;
        let lag = u_fs_dot * (-2.0 * m * w);
        let axial = u_fs * (m * w);
        let (h_w, phi_w) = (sc.h * w, sc.phi * w);
        // Column by column of the field matrix (contiguous reads, no index checks).
        for (((fi, col), &xi), &api) in f
            .as_mut_slice()
            .iter_mut()
            .zip(sh.as_slice().chunks_exact(sh.nrows()))
            .zip(ws.x.as_slice())
            .zip(ws.a_p.as_slice())
        {
            let col = &col[..row::COUNT];
            *fi += -(h_w * col[row::PHI]) - phi_w * xi - tension * api
                + lag * col[row::V]
                + axial * col[row::U];
        }
    }

    /// The foreshortening at the state of the last [`Self::add_force`] with this `ws`.
    pub fn foreshortening_of(
        &self,
        p: &DVector<T>,
        pdot: &DVector<T>,
        ws: &Workspace<T>,
    ) -> Foreshortening<T> {
        self.foreshortening_from(ws.a_p.clone(), p, pdot)
    }

    /// The foreshortening at (p, ṗ), for a state whose force was not evaluated.
    pub fn foreshortening_at(&self, p: &DVector<T>, pdot: &DVector<T>) -> Foreshortening<T> {
        self.foreshortening_from(&self.foreshortening * p, p, pdot)
    }

    /// u_fs, u̇_fs and ṗᵀAṗ from A p (A is symmetric: u̇_fs = −pᵀAṗ = −ṗᵀ(A p)).
    fn foreshortening_from(
        &self,
        a_p: DVector<T>,
        p: &DVector<T>,
        pdot: &DVector<T>,
    ) -> Foreshortening<T> {
        Foreshortening {
            u: p.dot(&a_p) * (-0.5),
            u_dot: -pdot.dot(&a_p),
            pdot_a_pdot: quadratic_form(&self.foreshortening, pdot),
            a_p,
        }
    }

    /// [`Self::add_force`] and the point's tangents added to `df_dp`, `df_dpdot`
    /// ([`Self::prepared_tangent`]); `dpx_dp`, `dpx_dpdot` are w·∂p_x/∂p and w·∂p_x/∂ṗ (the
    /// weighted axial-load gradients the strip tangent already gives).
    #[allow(clippy::too_many_arguments)]
    pub fn add_force_and_tangent(
        &self,
        f: &mut DVector<T>,
        df_dp: &mut DMatrix<T>,
        df_dpdot: &mut DMatrix<T>,
        input: &PointInput<'_, T>,
        p: &DVector<T>,
        pdot: &DVector<T>,
        v_dot: T,
        p_x: T,
        dpx_dp: &DVector<T>,
        dpx_dpdot: &DVector<T>,
        ws: &mut Workspace<T>,
    ) {
        let sc = self.prepare(input, p, pdot, ws, true);
        self.add_prepared_force(f, input, p, pdot, v_dot, p_x, ws, sc);
        self.prepared_tangent(
            df_dp.as_mut_slice(),
            df_dpdot.as_mut_slice(),
            input,
            sc.phi,
            v_dot,
            p_x,
            dpx_dp,
            dpx_dpdot,
            ws,
        );
    }

    /// The tangent part, with `ws` holding this point's [`Self::prepare`]d vectors.
    ///
    /// ∂F/∂p gains −w ∇²ΔU = −w [S_φ Xᵀ + X S_φᵀ + φ(−R5 kbᵀ − kb R5ᵀ + R6 kaᵀ + ka R6ᵀ)], the
    /// tension −w (p_x + 2m v̇) A with its load gradient −A p ⊗ w∂p_x/∂p, the lag Coriolis
    /// 2m w S_v (Aṗ)ᵀ and the axial −m w S_u (A p)ᵀ; ∂F/∂ṗ gains
    /// −A p ⊗ (w∂p_x/∂ṗ + 2m w S_v) + 2m w S_v (A p)ᵀ. Nine rank-one terms and the tension, added
    /// column by column: each column is one pass of ten n-vector multiply–adds over contiguous
    /// slices, which the compiler vectorizes (n = 8 is one AVX-512 register per vector).
    #[allow(clippy::too_many_arguments)]
    fn prepared_tangent(
        &self,
        df_dp: &mut [T],
        df_dpdot: &mut [T],
        input: &PointInput<'_, T>,
        phi: T,
        v_dot: T,
        p_x: T,
        dpx_dp: &DVector<T>,
        dpx_dpdot: &DVector<T>,
        ws: &Workspace<T>,
    ) {
        let n = ws.x.len();
        let (w, m) = (input.weight, input.mass);
        let tension = (p_x + v_dot * (2.0 * m)) * w;
        let neg_w = T::from(-w);
        let pw = phi * w;
        let two_mw = 2.0 * m * w;
        let mw = m * w;
        let s_phi = &ws.s_phi.as_slice()[..n];
        let x = &ws.x.as_slice()[..n];
        let r5 = &ws.r5.as_slice()[..n];
        let kb = &ws.kb.as_slice()[..n];
        let r6 = &ws.r6.as_slice()[..n];
        let ka = &ws.ka.as_slice()[..n];
        let a_p = &ws.a_p.as_slice()[..n];
        let s_v = &ws.s_v.as_slice()[..n];
        let s_u = &ws.s_u.as_slice()[..n];
        let a_pdot = &ws.a_pdot.as_slice()[..n];
        let dpx = &dpx_dp.as_slice()[..n];
        let dpx_v = &dpx_dpdot.as_slice()[..n];
        let fs = self.foreshortening.as_slice();
        for (j, (col, a_col)) in df_dp
            .chunks_exact_mut(n)
            .zip(fs.chunks_exact(n))
            .enumerate()
        {
            // The coefficients of column j of each rank-one term.
            let c = [
                x[j] * neg_w,
                s_phi[j] * neg_w,
                kb[j] * pw,
                r5[j] * pw,
                -(ka[j] * pw),
                -(r6[j] * pw),
                -dpx[j],
                a_pdot[j] * two_mw,
                -(a_p[j] * mw),
            ];
            for i in 0..n {
                col[i] += s_phi[i] * c[0]
                    + x[i] * c[1]
                    + r5[i] * c[2]
                    + kb[i] * c[3]
                    + r6[i] * c[4]
                    + ka[i] * c[5]
                    + a_p[i] * c[6]
                    + s_v[i] * c[7]
                    + s_u[i] * c[8]
                    - a_col[i] * tension;
            }
        }
        for (j, col) in df_dpdot.chunks_exact_mut(n).enumerate() {
            let c_ap = -dpx_v[j] - s_v[j] * two_mw;
            let c_sv = a_p[j] * two_mw;
            for i in 0..n {
                col[i] += a_p[i] * c_ap + s_v[i] * c_sv;
            }
        }
    }
}

impl ModeratePoint<f64> {
    /// ∂F/∂θ_c of the point's terms at (p, ṗ) (the section pitch θ = θ_c + θ_b), with
    /// `dpx_dx` the point's ∂p_x/∂x_k (unweighted): out[:, k] += −w ∂p_x/∂x_k A p for every k,
    /// and out[:, k] += dθ_c/dx_k · (−w ∂∇ΔU/∂θ) for the three controls (`dtheta`).
    pub fn add_trim_tangent(
        &self,
        out: &mut DMatrix<f64>,
        input: &PointInput<'_, f64>,
        p: &DVector<f64>,
        dpx_dx: &[f64; 6],
        dtheta: [f64; 3],
        ws: &mut Workspace<f64>,
    ) {
        let sc = self.prepare(input, p, p, ws, true);
        let w = input.weight;
        let sh = input.shapes;
        let [k55, k56, k66] = self.bending;
        let n = p.len();
        // θ-derivatives: ka′ = −kb, kb′ = ka, R5′ = −K55 kb + K56 ka, R6′ = −K56 kb + K66 ka,
        // κ_a′ = −κ_b, κ_b′ = κ_a.
        let r5p = |i: usize| -k55 * ws.kb[i] + k56 * ws.ka[i];
        let r6p = |i: usize| -k56 * ws.kb[i] + k66 * ws.ka[i];
        let mf_p: f64 = (0..n).map(|i| r5p(i) * p[i]).sum();
        let ml_p: f64 = (0..n).map(|i| r6p(i) * p[i]).sum();
        let (ka_s, kb_s) = (sc.kappa_a, sc.kappa_b);
        let (mf, ml) = (sc.m_f, sc.m_l);
        // h = −M_f κ_b + M_l κ_a.
        let h_p = -mf_p * kb_s - mf * ka_s + ml_p * ka_s - ml * kb_s;
        for i in 0..n {
            // X = −κ_b R5 − M_f kb + κ_a R6 + M_l ka, differentiated term by term.
            let x_p = -ka_s * ws.r5[i]
                - kb_s * r5p(i)
                - mf_p * ws.kb[i]
                - mf * ws.ka[i]
                - kb_s * ws.r6[i]
                + ka_s * r6p(i)
                + ml_p * ws.ka[i]
                - ml * ws.kb[i];
            let d_force = -w * (h_p * sh[(row::PHI, i)] + sc.phi * x_p);
            for (k, &dk) in dtheta.iter().enumerate() {
                out[(i, k)] += d_force * dk;
            }
            for (k, &dp) in dpx_dx.iter().enumerate() {
                out[(i, k)] -= w * dp * ws.a_p[i];
            }
        }
    }
}
