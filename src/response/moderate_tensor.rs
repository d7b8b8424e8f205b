//! The moderate-deflection tangents summed over the span once per design, as constant
//! third-order tensors (PHYSICS.md §3.7; the terms of [`super::moderate`]).
//!
//! Every part of ∂F/∂p and ∂F/∂ṗ of the moderate-deflection terms that does not involve the
//! aerodynamic axial load p_x is linear in (p, ṗ) and a trigonometric polynomial of degree 2 in
//! the control pitch θ_c. With the point's built-in pitch θ_b, θ = θ_c + θ_b, and the five
//! linear forms W = S_w″·p, V = S_v″·p, Φ = S_φ·p, M₀ = ms₀·p, M₁ = ms₁·p, the cubic energy
//! ΔU = φ(−M_f κ_b + M_l κ_a) of the module docs of [`super::moderate`] expands to
//!
//! ```text
//! ΔU = Φ [cosθ (M₁W − M₀V) − sinθ (M₀W + M₁V)
//!         + cos2θ (K_d WV + K56 (W² − V²)) + sin2θ (½K_d (W² − V²) − 2 K56 WV)],  K_d = K66 − K55
//!    = Φ Σ_b f_b(θ_c) pᵀN_b p,   f_b ∈ {cosθ_c, sinθ_c, cos2θ_c, sin2θ_c}
//! ```
//!
//! (θ_b folded into the symmetric N_b by angle addition). So −w ∇²ΔU = Σ_k p_k Σ_b f_b T_{b,k}
//! with T_{b,k} = −2w (S_φ n_kᵀ + n_k S_φᵀ + S_φ[k] N_b), n_k the k-th column of N_b. The
//! remaining terms linear in the state are, with A the point's foreshortening matrix:
//!
//! ```text
//! ∂F/∂p  ∋ −m w S_u (A p)ᵀ                 → p_k  E_k,  E_k = −m w S_u A[:,k]ᵀ
//!          2m w S_v (A ṗ)ᵀ − 2m w (S_v·ṗ) A → ṗ_k  P_k,  P_k = 2m w (S_v A[:,k]ᵀ − S_v[k] A)
//! ∂F/∂ṗ  ∋ 2m w (S_v (A p)ᵀ − A p S_vᵀ)     → p_k  G_k,  G_k = 2m w (S_v A[:,k]ᵀ − A[:,k] S_vᵀ)
//! ```
//!
//! all summed over the span points here, once per modal model. A force tangent then needs only
//! 7n contiguous n²-long multiply–adds for them, instead of 12 rank-one terms of length n per
//! column and point, and per point only the terms with p_x: −w p_x A and the rank-one
//! −A p (w∂p_x/∂(p, ṗ))ᵀ, which [`crate::response::rotor::RotorSystem::force_tangent_into`]
//! takes into its load-gradient product by using S_u − A p as the point's axial output shape.
//! The sums are those of the per-point tangents of [`super::moderate`], in another order
//! (tests/moderate_deflection.rs compares the two).

use super::rotor::{row, SpanPoint};
use crate::scalar::Scalar;

/// Number of p-weighted slots per mode: the constant E_k and the four pitch harmonics.
const P_SLOTS: usize = 5;

/// The span-summed tensors of the module docs for an n-mode model.
#[derive(Debug, Clone)]
pub struct ModerateTensors<T: Scalar = f64> {
    n: usize,
    /// For mode k, the n² blocks (column-major n × n) [E_k, T_{cos,k}, T_{sin,k}, T_{cos2,k},
    /// T_{sin2,k}], then P_k: (P_SLOTS + 1)·n² per mode, modes in order.
    on_df_dp: Vec<T>,
    /// G_k for mode k, n² each.
    on_df_dpdot: Vec<T>,
}

/// out += α (x yᵀ + y xᵀ)/2 on the column-major n × n `out`.
fn add_sym<T: Scalar>(out: &mut [T], alpha: T, x: &[T], y: &[T]) {
    let n = x.len();
    let half = alpha * 0.5;
    for (j, col) in out.chunks_exact_mut(n).enumerate() {
        let (xj, yj) = (x[j] * half, y[j] * half);
        for i in 0..n {
            col[i] += x[i] * yj + y[i] * xj;
        }
    }
}

impl<T: Scalar> ModerateTensors<T> {
    /// The tensors of the model's span points, or `None` when no point has moderate-deflection
    /// data (the linear structure).
    pub fn build(points: &[SpanPoint<T>]) -> Option<Self> {
        let n = points
            .iter()
            .find(|pt| pt.moderate.is_some())?
            .shapes
            .ncols();
        let nn = n * n;
        let stride = (P_SLOTS + 1) * nn;
        let mut on_df_dp = vec![T::zero(); n * stride];
        let mut on_df_dpdot = vec![T::zero(); n * nn];
        let mut basis = vec![vec![T::zero(); nn]; 4];
        let rows =
            |pt: &SpanPoint<T>, r: usize| -> Vec<T> { pt.shapes.row(r).iter().copied().collect() };
        for pt in points {
            let Some(md) = &pt.moderate else { continue };
            let (w, m) = (pt.weight, pt.mass);
            let (a, b, f) = (rows(pt, row::W_XX), rows(pt, row::V_XX), rows(pt, row::PHI));
            let (sv, su) = (rows(pt, row::V), rows(pt, row::U));
            let ms: Vec<Vec<T>> = (0..2)
                .map(|r| md.moment_shapes.row(r).iter().copied().collect())
                .collect();
            let [k55, k56, k66] = md.bending;
            let kd = k66 - k55;
            let (sb, cb) = pt.builtin_pitch.sin_cos();
            let (s2b, c2b) = (2.0 * pt.builtin_pitch).sin_cos();
            // N_X1 = sym(ms₁, S_w″) − sym(ms₀, S_v″), N_X2 = sym(ms₀, S_w″) + sym(ms₁, S_v″),
            // N_Y1 = K_d sym(S_w″, S_v″) + K56 (S_w″S_w″ᵀ − S_v″S_v″ᵀ),
            // N_Y2 = ½K_d (S_w″S_w″ᵀ − S_v″S_v″ᵀ) − 2K56 sym(S_w″, S_v″);
            // then N_cos = cb N_X1 − sb N_X2, N_sin = −sb N_X1 − cb N_X2,
            // N_cos2 = c2b N_Y1 + s2b N_Y2, N_sin2 = −s2b N_Y1 + c2b N_Y2.
            for nb in basis.iter_mut() {
                nb.fill(T::zero());
            }
            let one = T::from(1.0);
            let (sb, cb, s2b, c2b) = (T::from(sb), T::from(cb), T::from(s2b), T::from(c2b));
            let x1 = [(one, &ms[1], &a), (-one, &ms[0], &b)];
            let x2 = [(one, &ms[0], &a), (one, &ms[1], &b)];
            for (alpha, x, y) in x1 {
                add_sym(&mut basis[0], alpha * cb, x, y);
                add_sym(&mut basis[1], -(alpha * sb), x, y);
            }
            for (alpha, x, y) in x2 {
                add_sym(&mut basis[0], -(alpha * sb), x, y);
                add_sym(&mut basis[1], -(alpha * cb), x, y);
            }
            // (coefficient in N_Y1, coefficient in N_Y2, x, y) of the three products.
            let y_terms = [
                (kd, k56 * (-2.0), &a, &b),
                (k56, kd * 0.5, &a, &a),
                (-k56, -(kd * 0.5), &b, &b),
            ];
            for (y1, y2, x, y) in y_terms {
                add_sym(&mut basis[2], y1 * c2b + y2 * s2b, x, y);
                add_sym(&mut basis[3], -(y1 * s2b) + y2 * c2b, x, y);
            }
            let fs = md.foreshortening.as_slice();
            let neg2w = T::from(-2.0 * w);
            let (mw, two_mw) = (T::from(m * w), T::from(2.0 * m * w));
            for k in 0..n {
                let block = &mut on_df_dp[k * stride..(k + 1) * stride];
                let a_k = &fs[k * n..(k + 1) * n];
                let (e_k, rest) = block.split_at_mut(nn);
                // E_k = −m w S_u A[:,k]ᵀ.
                for (j, col) in e_k.chunks_exact_mut(n).enumerate() {
                    let c = a_k[j] * mw;
                    for i in 0..n {
                        col[i] -= su[i] * c;
                    }
                }
                // T_{b,k} = −2w (S_φ n_kᵀ + n_k S_φᵀ + S_φ[k] N_b).
                let cfk = f[k] * neg2w;
                for (t, nb) in rest.chunks_exact_mut(nn).zip(&basis) {
                    let n_k = &nb[k * n..(k + 1) * n];
                    for (j, col) in t.chunks_exact_mut(n).enumerate() {
                        let (cf, cn) = (n_k[j] * neg2w, f[j] * neg2w);
                        let nb_col = &nb[j * n..(j + 1) * n];
                        for i in 0..n {
                            col[i] += f[i] * cf + n_k[i] * cn + nb_col[i] * cfk;
                        }
                    }
                }
                // P_k = 2m w (S_v A[:,k]ᵀ − S_v[k] A).
                let p_k = &mut rest[4 * nn..];
                for (j, (col, a_col)) in p_k.chunks_exact_mut(n).zip(fs.chunks_exact(n)).enumerate()
                {
                    let (c1, c2) = (a_k[j] * two_mw, sv[k] * two_mw);
                    for i in 0..n {
                        col[i] += sv[i] * c1 - a_col[i] * c2;
                    }
                }
                // G_k = 2m w (S_v A[:,k]ᵀ − A[:,k] S_vᵀ).
                let g_k = &mut on_df_dpdot[k * nn..(k + 1) * nn];
                for (j, col) in g_k.chunks_exact_mut(n).enumerate() {
                    let (c1, c2) = (a_k[j] * two_mw, sv[j] * two_mw);
                    for i in 0..n {
                        col[i] += sv[i] * c1 - a_k[i] * c2;
                    }
                }
            }
        }
        Some(Self {
            n,
            on_df_dp,
            on_df_dpdot,
        })
    }

    /// Adds the state-linear moderate-deflection tangents at (p, ṗ) and control pitch θ_c,
    /// given (sin θ_c, cos θ_c), to the column-major n × n `df_dp` and `df_dpdot`.
    pub fn add_tangent(
        &self,
        df_dp: &mut [T],
        df_dpdot: &mut [T],
        p: &[T],
        pdot: &[T],
        tc_sin_cos: (T, T),
    ) {
        let (n, nn) = (self.n, self.n * self.n);
        let (s, c) = tc_sin_cos;
        let (c2, s2) = (c * c - s * s, s * c * 2.0);
        let stride = (P_SLOTS + 1) * nn;
        let df_dp = &mut df_dp[..nn];
        let df_dpdot = &mut df_dpdot[..nn];
        for k in 0..n {
            let pk = p[k];
            let w = [pk, pk * c, pk * s, pk * c2, pk * s2, pdot[k]];
            let block = &self.on_df_dp[k * stride..(k + 1) * stride];
            let (t0, rest) = block.split_at(nn);
            let (t1, rest) = rest.split_at(nn);
            let (t2, rest) = rest.split_at(nn);
            let (t3, rest) = rest.split_at(nn);
            let (t4, t5) = rest.split_at(nn);
            for i in 0..nn {
                df_dp[i] += t0[i] * w[0]
                    + t1[i] * w[1]
                    + t2[i] * w[2]
                    + t3[i] * w[3]
                    + t4[i] * w[4]
                    + t5[i] * w[5];
            }
            let g = &self.on_df_dpdot[k * nn..(k + 1) * nn];
            for i in 0..nn {
                df_dpdot[i] += g[i] * pk;
            }
        }
    }
}
