//! Exact tangents of the strip loads with respect to the local blade state, chained by hand
//! (PHYSICS.md §4.1–§4.3; the exactness rule of §9.5).
//!
//! The strip loads l = (p_x, p_y, p_z, q_φ) of [`super::strip::section_loads`] depend on the
//! eleven local variables z = (u, v, v′, w, w′, θ, u̇, v̇, ẇ, ẇ′, θ̇) (indices in [`local`]), but
//! every intermediate depends on only a few of them, so the Jacobian ∂l/∂z is built by the chain
//! rule through those intermediates instead of by pushing eleven-component duals through the
//! whole computation:
//!
//! 1. W = (μ cosψ − u̇ + v, −(x + u + v̇ + μ sinψ), −(λ + ẇ)) is linear (unit entries) in
//!    (v, u̇, u, v̇, ẇ), and D = T_DR(v′, w′) W, so
//!    ∂D/∂v = T_{·0}, ∂D/∂u̇ = −T_{·0}, ∂D/∂u = ∂D/∂v̇ = −T_{·1}, ∂D/∂ẇ = −T_{·2},
//!    ∂D/∂v′ = (∂T/∂v′) W, ∂D/∂w′ = (∂T/∂w′) W; (U_R, U_T, U_P) = (D_x, −D_y, −D_z).
//! 2. The circulatory core (U_T, U_P, U_R, θ, θ̇) → (F_x′, F_y′, F_z′, M̄) of §4.2 by hand:
//!    ∂U/∂(U_T, U_P) = (U_T, U_P)/U, ∂φ_in/∂(U_T, U_P) = (−U_P, U_T)/U², the pitch-rate term
//!    r = (c̄/2) θ̇ U_T/(U_T² + ε²) with ∂r/∂U_T = (c̄/2) θ̇ (ε² − U_T²)/(U_T² + ε²)², the
//!    coefficient slopes of [`super::airfoil::coefficients_with_slopes`], then the product rule
//!    on F_y′ = q U (−U_P C_l − U_T C_d), F_z′ = q U (U_T C_l − U_P C_d), F_x′ = q C_d U U_R and
//!    M̄ = q c̄ U² C_m + x̄_A (F_z′ cosθ − F_y′ sinθ).
//! 3. The noncirculatory loads (§4.3) are linear in (U_T θ̇, ẇ′, w′) times sinθ, cosθ.
//! 4. p^R = T_DRᵀ F: ∂p/∂z = T_DRᵀ ∂F/∂z, plus (∂T_DR/∂v′)ᵀ F and (∂T_DR/∂w′)ᵀ F.
//!
//! The branches (zero loads at U = 0 and in the neglected reverse-flow region, the pitch-rate
//! term only for U_T > 0, the reverse-flow α_e shift, the lift-law break, the frozen
//! Prandtl–Glauert factor above M = 0.95) are those of the value computation, and the values
//! are computed with the same operations as [`super::strip::section_loads`]. The result agrees
//! with an eleven-component dual evaluation of `section_loads` to rounding
//! (tests/force_tangent.rs). Generic over the scalar, so that T = Dual64 gives the exact
//! directional derivative of the tangents themselves.

use num_dual::DualNum;

use super::airfoil::{coefficients_with_slopes, wrap_pi, AirfoilSettings};
use super::strip::{
    noncirculatory_gains, relative_wind, t_dr, velocities_from, AeroConstants, FlightState,
    SectionKinematics, SectionLoads, Velocities,
};

/// Indices of the local kinematic variables in a load gradient.
pub mod local {
    pub const U: usize = 0;
    pub const V: usize = 1;
    pub const V_X: usize = 2;
    pub const W: usize = 3;
    pub const W_X: usize = 4;
    /// Total pitch θ (= φ + the prescribed pitch, so ∂/∂θ = ∂/∂φ).
    pub const THETA: usize = 5;
    pub const U_DOT: usize = 6;
    pub const V_DOT: usize = 7;
    pub const W_DOT: usize = 8;
    pub const W_X_DOT: usize = 9;
    /// θ̇ (∂/∂θ̇ = ∂/∂φ̇).
    pub const THETA_DOT: usize = 10;
    /// Number of local variables.
    pub const COUNT: usize = 11;
}

/// A gradient over the local variables of [`local`].
pub type LocalGradient<T> = [T; local::COUNT];

/// Section loads in frame R with their gradients over the local variables:
/// `grad[o][k]` = ∂(p_x, p_y, p_z, q_φ)_o / ∂z_k.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionLoadsTangent<T> {
    pub loads: SectionLoads<T>,
    pub grad: [LocalGradient<T>; 4],
}

/// Columns of the partials of the frame-D loads over the intermediates: the air velocities,
/// the pitch and its rate, and the slopes that enter the noncirculatory U̇_P directly.
const UT: usize = 0;
const UP: usize = 1;
const UR: usize = 2;
const TH: usize = 3;
const THD: usize = 4;
const WX: usize = 5;
const WXD: usize = 6;
const NMID: usize = 7;

/// Frame-D loads (F_x′, F_y′, F_z′, M̄) and their partials over the intermediates.
struct DLoads<T> {
    f: [T; 4],
    d: [[T; NMID]; 4],
}

/// The circulatory loads of [`super::strip::circulatory_loads`] (same operations) with their
/// partials over (U_T, U_P, U_R, θ, θ̇), accumulated into `out`; `(st, ct)` = sin_cos θ.
fn circulatory_into<T: DualNum<Primitive = f64> + Copy>(
    vel: &Velocities<T>,
    theta: T,
    (st, ct): (T, T),
    theta_dot: T,
    airfoil: &AirfoilSettings,
    consts: &AeroConstants,
    out: &mut DLoads<T>,
) {
    let (ut, up) = (vel.ut, vel.up);
    let u2 = ut * ut + up * up;
    // The value path returns zero loads here, so the tangents vanish too.
    if u2.re() < 1e-24 || (!airfoil.reverse_flow && ut.re() < 0.0) {
        return;
    }
    let u = u2.sqrt();
    let cbar = consts.chord_over_radius;
    let q = consts.lock_number / (6.0 * airfoil.cl_alpha);
    let phi_in = up.atan2(ut);
    let mut alpha = wrap_pi(theta - phi_in);
    // ∂α over (U_T, U_P, θ, θ̇): −∂φ_in, plus the pitch-rate term.
    let mut da_ut = up / u2;
    let da_up = -ut / u2;
    let mut da_thd = T::zero();
    if ut.re() > 0.0 {
        let eps = consts.pitch_rate_cutoff;
        let den = ut * ut + eps * eps;
        alpha += theta_dot * ut * (0.5 * cbar) / den;
        da_ut += theta_dot * (0.5 * cbar) * (-(ut * ut) + eps * eps) / (den * den);
        da_thd = ut * (0.5 * cbar) / den;
    }
    let du_ut = ut / u;
    let du_up = up / u;
    let (co, sl) = coefficients_with_slopes(airfoil, alpha, u);
    // C_l(α, U), C_d(α) over (U_T, U_P, θ, θ̇); ∂α/∂θ = 1.
    let dcl = [
        sl.dcl_dalpha * da_ut + sl.dcl_du * du_ut,
        sl.dcl_dalpha * da_up + sl.dcl_du * du_up,
        sl.dcl_dalpha,
        sl.dcl_dalpha * da_thd,
    ];
    let dcd = [
        sl.dcd_dalpha * da_ut,
        sl.dcd_dalpha * da_up,
        sl.dcd_dalpha,
        sl.dcd_dalpha * da_thd,
    ];
    let cols = [UT, UP, TH, THD];
    let du = [du_ut, du_up, T::zero(), T::zero()];

    // F_y′ = q U a_y, a_y = −U_P C_l − U_T C_d; F_z′ = q U a_z, a_z = U_T C_l − U_P C_d.
    let a_y = -up * co.cl - ut * co.cd;
    let a_z = ut * co.cl - up * co.cd;
    let fy = u * a_y * q;
    let fz = u * a_z * q;
    let mut dfy = [T::zero(); 4];
    let mut dfz = [T::zero(); 4];
    for j in 0..4 {
        let mut day = -up * dcl[j] - ut * dcd[j];
        let mut daz = ut * dcl[j] - up * dcd[j];
        if j == 0 {
            day -= co.cd;
            daz += co.cl;
        } else if j == 1 {
            day -= co.cl;
            daz -= co.cd;
        }
        dfy[j] = (du[j] * a_y + u * day) * q;
        dfz[j] = (du[j] * a_z + u * daz) * q;
    }
    if consts.radial_drag {
        let fx = co.cd * u * vel.ur * q;
        out.f[0] += fx;
        for j in 0..4 {
            out.d[0][cols[j]] += (dcd[j] * u + co.cd * du[j]) * vel.ur * q;
        }
        out.d[0][UR] += co.cd * u * q;
    }
    let x_a = if co.reversed {
        consts.ac_offset - 0.5 * cbar
    } else {
        consts.ac_offset
    };
    let normal = fz * ct - fy * st;
    let m = u2 * co.cm * (q * cbar) + normal * x_a;
    out.f[1] += fy;
    out.f[2] += fz;
    out.f[3] += m;
    // ∂(U²)/∂(U_T, U_P) = 2(U_T, U_P); ∂(normal)/∂θ also has −(F_z′ sinθ + F_y′ cosθ).
    let du2 = [ut * 2.0, up * 2.0, T::zero(), T::zero()];
    for j in 0..4 {
        let mut dn = dfz[j] * ct - dfy[j] * st;
        if j == 2 {
            dn -= fz * st + fy * ct;
        }
        out.d[1][cols[j]] += dfy[j];
        out.d[2][cols[j]] += dfz[j];
        out.d[3][cols[j]] += du2[j] * co.cm * (q * cbar) + dn * x_a;
    }
}

/// The velocity-level noncirculatory loads of [`super::strip::noncirculatory_loads`] (same
/// operations) with their partials over (U_T, θ, θ̇, w′, ẇ′), accumulated into `out`;
/// `(s, c)` = sin_cos ψ, `(st, ct)` = sin_cos θ.
#[allow(clippy::too_many_arguments)]
fn noncirculatory_into<T: DualNum<Primitive = f64> + Copy>(
    kin: &SectionKinematics<T>,
    flight: &FlightState<T>,
    (s, c): (T, T),
    (st, ct): (T, T),
    vel: &Velocities<T>,
    airfoil: &AirfoilSettings,
    consts: &AeroConstants,
    out: &mut DLoads<T>,
) {
    let cbar = consts.chord_over_radius;
    let (k_l, k_m) = noncirculatory_gains(airfoil, consts);
    // U̇_P = ∂λ/∂ψ + μ(ẇ′ cosψ − w′ sinψ), as in strip::up_rate_velocity_part.
    let up_dot = flight.dlambda_dpsi + flight.mu * (kin.w_dot_prime * c - kin.w_prime * s);
    let ut_th = vel.ut * kin.theta_dot;
    let l_nc = (ut_th - up_dot + kin.theta_ddot_known * (0.25 * cbar)) * k_l;
    let m_nc = -(ut_th - up_dot * 0.5 + kin.theta_ddot_known * (3.0 / 16.0 * cbar)) * k_m;
    out.f[1] += -l_nc * st;
    out.f[2] += l_nc * ct;
    out.f[3] += m_nc;
    let dup_dot_wxd = flight.mu * c;
    let dup_dot_wx = -flight.mu * s;
    // ∂(U_T θ̇ − U̇_P) over (U_T, θ̇, w′, ẇ′); l_nc = k_L (·), m_nc = −k_M (U_T θ̇ − ½U̇_P).
    let g = [
        (UT, kin.theta_dot, kin.theta_dot),
        (THD, vel.ut, vel.ut),
        (WX, -dup_dot_wx, -dup_dot_wx * 0.5),
        (WXD, -dup_dot_wxd, -dup_dot_wxd * 0.5),
    ];
    for (col, dl, dm) in g {
        let dl = dl * k_l;
        out.d[1][col] -= dl * st;
        out.d[2][col] += dl * ct;
        out.d[3][col] -= dm * k_m;
    }
    out.d[1][TH] -= l_nc * ct;
    out.d[2][TH] -= l_nc * st;
}

/// [`super::strip::section_loads`] with its exact gradients over the local variables.
pub fn section_loads_tangent<T: DualNum<Primitive = f64> + Copy>(
    kin: &SectionKinematics<T>,
    flight: &FlightState<T>,
    airfoil: &AirfoilSettings,
    consts: &AeroConstants,
) -> SectionLoadsTangent<T> {
    section_loads_tangent_at(kin, flight, flight.psi.sin_cos(), airfoil, consts)
}

/// [`section_loads_tangent`] with `(sinψ, cosψ)` of `flight.psi` given (`flight.psi.sin_cos()`),
/// so that a caller evaluating every span point at one azimuth computes it once instead of once
/// per point. The results are identical.
pub fn section_loads_tangent_at<T: DualNum<Primitive = f64> + Copy>(
    kin: &SectionKinematics<T>,
    flight: &FlightState<T>,
    (s, c): (T, T),
    airfoil: &AirfoilSettings,
    consts: &AeroConstants,
) -> SectionLoadsTangent<T> {
    let z = T::zero();
    // The velocities as in strip::velocities, keeping W and T_DR for the chain rule.
    let w_r = relative_wind(kin, flight, (s, c));
    let t = t_dr(kin.v_prime, kin.w_prime);
    let vel = velocities_from(&w_r, &t);
    let sc_theta = kin.theta.sin_cos();
    let mut dl = DLoads {
        f: [z; 4],
        d: [[z; NMID]; 4],
    };
    circulatory_into(
        &vel,
        kin.theta,
        sc_theta,
        kin.theta_dot,
        airfoil,
        consts,
        &mut dl,
    );
    if airfoil.noncirculatory {
        noncirculatory_into(
            kin,
            flight,
            (s, c),
            sc_theta,
            &vel,
            airfoil,
            consts,
            &mut dl,
        );
    }

    // Step 1: ∂D/∂z for D = T_DR W (only v, u̇, u, v̇, ẇ, v′, w′ enter).
    let (vp, wp) = (kin.v_prime, kin.w_prime);
    let mut d_d = [[z; local::COUNT]; 3];
    for (i, row) in d_d.iter_mut().enumerate() {
        row[local::V] = t[i][0];
        row[local::U_DOT] = -t[i][0];
        row[local::U] = -t[i][1];
        row[local::V_DOT] = -t[i][1];
        row[local::W_DOT] = -t[i][2];
    }
    // ∂T/∂v′ = [[−v′, 1, 0], [−1, −v′, 0], [0, −w′, 0]], ∂T/∂w′ = [[−w′, 0, 1], 0, [−1, −v′, −w′]].
    d_d[0][local::V_X] = -vp * w_r[0] + w_r[1];
    d_d[1][local::V_X] = -w_r[0] - vp * w_r[1];
    d_d[2][local::V_X] = -wp * w_r[1];
    d_d[0][local::W_X] = -wp * w_r[0] + w_r[2];
    d_d[2][local::W_X] = -w_r[0] - vp * w_r[1] - wp * w_r[2];

    // Step 2–3 chained: ∂F/∂z = Σ_mid ∂F/∂mid ∂mid/∂z, with U_R = D_x, U_T = −D_y, U_P = −D_z.
    let mut df = [[z; local::COUNT]; 4];
    for (r, row) in df.iter_mut().enumerate() {
        let p = &dl.d[r];
        for k in 0..local::COUNT {
            row[k] = p[UR] * d_d[0][k] - p[UT] * d_d[1][k] - p[UP] * d_d[2][k];
        }
        row[local::THETA] += p[TH];
        row[local::THETA_DOT] += p[THD];
        row[local::W_X] += p[WX];
        row[local::W_X_DOT] += p[WXD];
    }

    // Step 4: p = T_DRᵀ (F_x′, F_y′, F_z′), q_φ = M̄.
    let f = [dl.f[0], dl.f[1], dl.f[2]];
    let col = |j: usize| t[0][j] * f[0] + t[1][j] * f[1] + t[2][j] * f[2];
    let loads = SectionLoads {
        px: col(0),
        py: col(1),
        pz: col(2),
        q_phi: dl.f[3],
    };
    let mut grad = [[z; local::COUNT]; 4];
    for j in 0..3 {
        for k in 0..local::COUNT {
            grad[j][k] = t[0][j] * df[0][k] + t[1][j] * df[1][k] + t[2][j] * df[2][k];
        }
    }
    // (∂T/∂v′)ᵀ F and (∂T/∂w′)ᵀ F.
    grad[0][local::V_X] += -vp * f[0] - f[1];
    grad[1][local::V_X] += f[0] - vp * f[1] - wp * f[2];
    grad[0][local::W_X] += -wp * f[0] - f[2];
    grad[1][local::W_X] += -vp * f[2];
    grad[2][local::W_X] += f[0] - wp * f[2];
    grad[3] = df[3];
    SectionLoadsTangent { loads, grad }
}
