//! Quasi-steady strip loads per unit length at the elastic axis (PHYSICS.md §4.1–§4.3).
//!
//! Nondimensional (§0.2): forces per length by m₀Ω²R, moments per length by m₀Ω²R²,
//! L̄ = (γ/(6a)) U² C_l, M̄ = (γ/(6a)) c̄ U² C_m.
//!
//! 1. Relative air velocity in frame R (§4.1 step 4):
//!    W = (μ cosψ − u̇ + v, −(x + u + v̇ + μ sinψ), −(λ + ẇ)).
//! 2. Deformed frame D by the second-order rotation T_DR of [HD74] (θ₁ = 0):
//!    U_R = (T_DR W)_x, U_T = −(T_DR W)_y, U_P = −(T_DR W)_z.
//! 3. α = wrap(θ₁ − atan2(U_P, U_T)) + (c̄/2) θ̇₁ U_T/(U_T² + ε²) (3/4-chord pitch rate, only for
//!    U_T > 0; the ε-regularized 1/U_T keeps it bounded as U_T → 0⁺), coefficients from
//!    [`super::airfoil`].
//! 4. Lift ⊥ relative wind, drag along it (valid in reverse flow):
//!    F_y′ = (γ/(6a)) U (−U_P C_l − U_T C_d), F_z′ = (γ/(6a)) U (U_T C_l − U_P C_d),
//!    F_x′ = (γ/(6a)) C_d U U_R (optional radial drag).
//! 5. Moment about the EA: M̄_φ = (γ/(6a)) c̄ U² C_m + x̄_A N, N the force normal to the chord,
//!    x̄_A the AC offset ahead of the EA (x̄_A − c̄/2 in reverse flow: the 3/4-chord point).
//! 6. Noncirculatory (§4.3, Theodorsen with C(k) = 1, EA at the quarter chord):
//!    L̄_nc = (πγc̄/(12a)) [U_T θ̇₁ − U̇_P + (c̄/4) θ̈₁] along the chord normal (−sinθ₁, cosθ₁)
//!    [PROJECT CHOICE], M̄_nc = −(πγc̄²/(24a)) [U_T θ̇₁ − ½U̇_P + (3/16) c̄ θ̈₁].
//!    Only the velocity-level part of U̇_P (∂λ/∂ψ + μ(ẇ′ cosψ − w′ sinψ)) and the prescribed
//!    control part of θ̈₁ enter the load; the ẅ and φ̈ parts form the constant apparent mass
//!    [`apparent_mass`] (small-angle direction z′, so that the mass stays constant, §5.2).
//! 7. Back to frame R with the same matrix: p^R = T_DRᵀ (F_x′, F_y′, F_z′).
//!
//! Generic over `T: DualNum<Primitive = f64> + Copy`: exact tangents ∂F/∂(state) come from dual numbers.

use num_dual::DualNum;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

use super::airfoil::{coefficients, wrap_pi, AirfoilSettings};
use crate::spec::ValidationErrors;

/// Blade state at one spanwise station (nondimensional, §0.2; dots are d/dψ, primes d/dx̄).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionKinematics<T> {
    /// Radial station x̄ = r/R of the undeformed elastic axis.
    pub x: T,
    pub u: T,
    pub u_dot: T,
    /// Lead-lag displacement, positive toward the leading edge (lead).
    pub v: T,
    pub v_dot: T,
    pub v_prime: T,
    /// Flap displacement, positive up.
    pub w: T,
    pub w_dot: T,
    pub w_prime: T,
    /// ẇ′ (enters U̇_P of the noncirculatory lift).
    pub w_dot_prime: T,
    /// Total pitch θ₁ = θ_c + θ_tw x + φ (rad, nose up).
    pub theta: T,
    pub theta_dot: T,
    /// The prescribed part of θ̈₁ (control pitch θ̈_c); the elastic φ̈ is in [`apparent_mass`].
    pub theta_ddot_known: T,
}

impl<T: DualNum<Primitive = f64> + Copy> SectionKinematics<T> {
    /// Undeformed, unmoving blade at station `x` with pitch `theta`.
    pub fn rigid(x: T, theta: T) -> Self {
        let z = T::from(0.0);
        Self {
            x,
            u: z,
            u_dot: z,
            v: z,
            v_dot: z,
            v_prime: z,
            w: z,
            w_dot: z,
            w_prime: z,
            w_dot_prime: z,
            theta,
            theta_dot: z,
            theta_ddot_known: z,
        }
    }
}

/// Flight state seen by one station at azimuth ψ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightState<T> {
    /// Advance ratio μ.
    pub mu: T,
    /// Inflow λ(x, ψ), positive down.
    pub lambda: T,
    /// ∂λ/∂ψ at (x, ψ).
    pub dlambda_dpsi: T,
    /// Azimuth ψ (rad, from downstream, in the direction of rotation).
    pub psi: T,
}

/// Rotor constants that scale the section loads.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AeroConstants {
    /// Lock number γ = ρ a c R⁴ / I_b.
    pub lock_number: f64,
    /// Chord over radius c̄ = c/R.
    pub chord_over_radius: f64,
    /// AC offset ahead of the EA in normal flow, x̄_A = x_A/R (0: EA at the quarter chord).
    #[serde(default)]
    pub ac_offset: f64,
    /// Include the radial (yawed-flow) drag F_x′.
    #[serde(default)]
    pub radial_drag: bool,
    /// ε of the regularized 1/U_T in the pitch-rate term (fraction of ΩR).
    #[serde(default = "default_cutoff")]
    pub pitch_rate_cutoff: f64,
}

fn default_cutoff() -> f64 {
    0.01
}

impl AeroConstants {
    /// Constants with the defaults for the optional fields.
    pub fn new(lock_number: f64, chord_over_radius: f64) -> Self {
        Self {
            lock_number,
            chord_over_radius,
            ac_offset: 0.0,
            radial_drag: false,
            pitch_rate_cutoff: default_cutoff(),
        }
    }

    pub fn validate(&self) -> Result<(), ValidationErrors> {
        let mut e = ValidationErrors::new();
        if !(self.lock_number.is_finite() && self.lock_number > 0.0) {
            e.push("/lock_number", "Lock number must be finite and positive");
        }
        if !(self.chord_over_radius.is_finite()
            && self.chord_over_radius > 0.0
            && self.chord_over_radius < 1.0)
        {
            e.push("/chord_over_radius", "c/R must lie in (0, 1)");
        }
        if !self.ac_offset.is_finite() {
            e.push("/ac_offset", "must be finite");
        }
        if !(self.pitch_rate_cutoff.is_finite() && self.pitch_rate_cutoff > 0.0) {
            e.push("/pitch_rate_cutoff", "must be finite and positive");
        }
        e.into_result()
    }
}

/// Air velocity components at the section (§0.1 signs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Velocities<T> {
    pub ut: T,
    pub up: T,
    pub ur: T,
}

/// Loads in the deformed section frame D: forces along x′, y′ (leading edge), z′, and the
/// moment about x′ (nose up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DFrameLoads<T> {
    pub fx: T,
    pub fy: T,
    pub fz: T,
    pub m: T,
}

/// Section loads per unit length at the EA, in frame R, nondimensional.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionLoads<T> {
    pub px: T,
    pub py: T,
    pub pz: T,
    /// Torsional moment about x′ (nose up).
    pub q_phi: T,
}

impl<T: DualNum<Primitive = f64> + Copy> SectionLoads<T> {
    /// The f64 part.
    pub fn re(&self) -> SectionLoads<f64> {
        SectionLoads {
            px: self.px.re(),
            py: self.py.re(),
            pz: self.pz.re(),
            q_phi: self.q_phi.re(),
        }
    }
    pub fn as_array(&self) -> [T; 4] {
        [self.px, self.py, self.pz, self.q_phi]
    }
}

/// Constant apparent-mass contribution per unit length (§4.3): the acceleration-proportional
/// noncirculatory loads are p_z = −(m_ww ẅ + m_wt φ̈), q_φ = −(m_tw ẅ + m_tt φ̈), so the
/// integrator adds [[m_ww, m_wt], [m_tw, m_tt]] to the (w, φ) block of the mass matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ApparentMass {
    pub m_ww: f64,
    pub m_wt: f64,
    pub m_tw: f64,
    pub m_tt: f64,
}

/// The second-order rotation T_DR of [HD74] at θ₁ = 0 (§4.1 step 5), rows = D axes.
pub fn t_dr<T: DualNum<Primitive = f64> + Copy>(v_prime: T, w_prime: T) -> [[T; 3]; 3] {
    let one = T::from(1.0);
    let z = T::from(0.0);
    let vv = v_prime * v_prime * 0.5;
    let ww = w_prime * w_prime * 0.5;
    [
        [one - vv - ww, v_prime, w_prime],
        [-v_prime, one - vv, z],
        [-w_prime, -v_prime * w_prime, one - ww],
    ]
}

/// U_T, U_P, U_R at the section, numerically from W and T_DR (§4.1).
pub fn velocities<T: DualNum<Primitive = f64> + Copy>(
    kin: &SectionKinematics<T>,
    flight: &FlightState<T>,
) -> Velocities<T> {
    let w_r = relative_wind(kin, flight, flight.psi.sin_cos());
    velocities_from(&w_r, &t_dr(kin.v_prime, kin.w_prime))
}

/// The relative air velocity in frame R, W = (μ cosψ − u̇ + v, −(x + u + v̇ + μ sinψ), −(λ + ẇ))
/// (§4.1 step 4), with (sinψ, cosψ) given.
pub fn relative_wind<T: DualNum<Primitive = f64> + Copy>(
    kin: &SectionKinematics<T>,
    flight: &FlightState<T>,
    (s, c): (T, T),
) -> [T; 3] {
    [
        flight.mu * c - kin.u_dot + kin.v,
        -(kin.x + kin.u + kin.v_dot + flight.mu * s),
        -(flight.lambda + kin.w_dot),
    ]
}

/// U_R = (T_DR W)_x, U_T = −(T_DR W)_y, U_P = −(T_DR W)_z (§4.1 step 5).
pub fn velocities_from<T: DualNum<Primitive = f64> + Copy>(
    w_r: &[T; 3],
    t: &[[T; 3]; 3],
) -> Velocities<T> {
    let wd = |i: usize| t[i][0] * w_r[0] + t[i][1] * w_r[1] + t[i][2] * w_r[2];
    Velocities {
        ur: wd(0),
        ut: -wd(1),
        up: -wd(2),
    }
}

/// The noncirculatory gains (k_L, k_M) = (πγc̄/(12a), πγc̄²/(24a)) of §4.3: L̄_nc = k_L[…],
/// M̄_nc = −k_M[…], shared by the loads, their tangents and the apparent mass.
pub fn noncirculatory_gains(airfoil: &AirfoilSettings, consts: &AeroConstants) -> (f64, f64) {
    let cbar = consts.chord_over_radius;
    let a = airfoil.cl_alpha;
    (
        PI * consts.lock_number * cbar / (12.0 * a),
        PI * consts.lock_number * cbar * cbar / (24.0 * a),
    )
}

/// Circulatory loads in frame D from the air velocities and the pitch (§4.2, §4.3 moment).
pub fn circulatory_loads<T: DualNum<Primitive = f64> + Copy>(
    vel: &Velocities<T>,
    theta: T,
    theta_dot: T,
    airfoil: &AirfoilSettings,
    consts: &AeroConstants,
) -> DFrameLoads<T> {
    circulatory_loads_at(vel, theta, theta.sin_cos(), theta_dot, airfoil, consts)
}

/// [`circulatory_loads`] with (sin θ₁, cos θ₁) given (the same values), so that the section
/// loads take them once for the circulatory and the noncirculatory parts.
fn circulatory_loads_at<T: DualNum<Primitive = f64> + Copy>(
    vel: &Velocities<T>,
    theta: T,
    sin_cos_theta: (T, T),
    theta_dot: T,
    airfoil: &AirfoilSettings,
    consts: &AeroConstants,
) -> DFrameLoads<T> {
    let z = T::from(0.0);
    let zero = DFrameLoads {
        fx: z,
        fy: z,
        fz: z,
        m: z,
    };
    let (ut, up) = (vel.ut, vel.up);
    let u2 = ut * ut + up * up;
    // At U = 0 there is no dynamic pressure and φ_in is undefined; the loads vanish continuously.
    if u2.re() < 1e-24 {
        return zero;
    }
    if !airfoil.reverse_flow && ut.re() < 0.0 {
        // Reverse-flow model off: the reverse-flow region is neglected [J80].
        return zero;
    }
    let u = u2.sqrt();
    let cbar = consts.chord_over_radius;
    let q = consts.lock_number / (6.0 * airfoil.cl_alpha);
    let phi_in = up.atan2(ut);
    let mut alpha = wrap_pi(theta - phi_in);
    if ut.re() > 0.0 {
        let eps = consts.pitch_rate_cutoff;
        alpha += theta_dot * ut * (0.5 * cbar) / (ut * ut + eps * eps);
    }
    let co = coefficients(airfoil, alpha, u);
    let fy = u * (-up * co.cl - ut * co.cd) * q;
    let fz = u * (ut * co.cl - up * co.cd) * q;
    let fx = if consts.radial_drag {
        co.cd * u * vel.ur * q
    } else {
        z
    };
    let x_a = if co.reversed {
        consts.ac_offset - 0.5 * cbar
    } else {
        consts.ac_offset
    };
    let (st, ct) = sin_cos_theta;
    let normal = fz * ct - fy * st;
    let m = u2 * co.cm * (q * cbar) + normal * x_a;
    DFrameLoads { fx, fy, fz, m }
}

/// The linearized (UMARC-like) variant of §4.2, for verification (T4.3):
/// L̄_c = (γ/6)[U_T²θ₁ − U_T U_P + (c̄/2) U_T θ̇₁] along z′ (θ̇₁ term dropped for U_T < 0),
/// D̄ = (γ/(6a)) C_d0 U_T², F_y′ = −(L̄_c U_P/U_T + D̄). No Prandtl–Glauert, no d₂α² drag.
/// Returns `None` at U_T = 0 where the in-plane form is singular.
pub fn linearized_loads<T: DualNum<Primitive = f64> + Copy>(
    vel: &Velocities<T>,
    theta: T,
    theta_dot: T,
    airfoil: &AirfoilSettings,
    consts: &AeroConstants,
) -> Option<DFrameLoads<T>> {
    let (ut, up) = (vel.ut, vel.up);
    if ut.re().abs() < 1e-12 {
        return None;
    }
    let g6 = consts.lock_number / 6.0;
    let rate = if ut.re() > 0.0 {
        ut * theta_dot * (0.5 * consts.chord_over_radius)
    } else {
        T::from(0.0)
    };
    let lc = (ut * ut * theta - ut * up + rate) * g6;
    let d = ut * ut * (consts.lock_number * airfoil.cd0 / (6.0 * airfoil.cl_alpha));
    Some(DFrameLoads {
        fx: T::from(0.0),
        fy: -(lc * up / ut + d),
        fz: lc,
        m: T::from(0.0),
    })
}

/// Velocity-level part of U̇_P (§4.3): ∂λ/∂ψ + μ(ẇ′ cosψ − w′ sinψ). The ẅ part is in the
/// apparent mass; products of slopes with rates (w′ v̇, ẇ′ v, …) are second order and dropped.
pub fn up_rate_velocity_part<T: DualNum<Primitive = f64> + Copy>(
    kin: &SectionKinematics<T>,
    flight: &FlightState<T>,
) -> T {
    up_rate_velocity_part_at(kin, flight, flight.psi.sin_cos())
}

/// [`up_rate_velocity_part`] with (sinψ, cosψ) given.
fn up_rate_velocity_part_at<T: DualNum<Primitive = f64> + Copy>(
    kin: &SectionKinematics<T>,
    flight: &FlightState<T>,
    (s, c): (T, T),
) -> T {
    flight.dlambda_dpsi + flight.mu * (kin.w_dot_prime * c - kin.w_prime * s)
}

/// Velocity-level noncirculatory loads in frame D (§4.3).
pub fn noncirculatory_loads<T: DualNum<Primitive = f64> + Copy>(
    kin: &SectionKinematics<T>,
    flight: &FlightState<T>,
    vel: &Velocities<T>,
    airfoil: &AirfoilSettings,
    consts: &AeroConstants,
) -> DFrameLoads<T> {
    noncirculatory_loads_at(
        kin,
        flight,
        flight.psi.sin_cos(),
        kin.theta.sin_cos(),
        vel,
        airfoil,
        consts,
    )
}

/// [`noncirculatory_loads`] with (sinψ, cosψ) and (sin θ₁, cos θ₁) given.
fn noncirculatory_loads_at<T: DualNum<Primitive = f64> + Copy>(
    kin: &SectionKinematics<T>,
    flight: &FlightState<T>,
    sin_cos_psi: (T, T),
    sin_cos_theta: (T, T),
    vel: &Velocities<T>,
    airfoil: &AirfoilSettings,
    consts: &AeroConstants,
) -> DFrameLoads<T> {
    let cbar = consts.chord_over_radius;
    let (k_l, k_m) = noncirculatory_gains(airfoil, consts);
    let up_dot = up_rate_velocity_part_at(kin, flight, sin_cos_psi);
    let ut_th = vel.ut * kin.theta_dot;
    let l_nc = (ut_th - up_dot + kin.theta_ddot_known * (0.25 * cbar)) * k_l;
    let m_nc = -(ut_th - up_dot * 0.5 + kin.theta_ddot_known * (3.0 / 16.0 * cbar)) * k_m;
    let (st, ct) = sin_cos_theta;
    DFrameLoads {
        fx: T::from(0.0),
        fy: -l_nc * st,
        fz: l_nc * ct,
        m: m_nc,
    }
}

/// The constant apparent-mass coefficients per unit length (§4.3); zero if noncirculatory
/// loads are switched off.
pub fn apparent_mass(airfoil: &AirfoilSettings, consts: &AeroConstants) -> ApparentMass {
    if !airfoil.noncirculatory {
        return ApparentMass {
            m_ww: 0.0,
            m_wt: 0.0,
            m_tw: 0.0,
            m_tt: 0.0,
        };
    }
    let cbar = consts.chord_over_radius;
    let (k_l, k_m) = noncirculatory_gains(airfoil, consts);
    // p_z,acc = k_L(−ẅ + (c̄/4)φ̈), q_acc = −k_M(−½ẅ + (3/16)c̄ φ̈)  ⇒  M_A = −∂(p_z, q)/∂(ẅ, φ̈).
    ApparentMass {
        m_ww: k_l,
        m_wt: -k_l * 0.25 * cbar,
        m_tw: -0.5 * k_m,
        m_tt: k_m * 3.0 / 16.0 * cbar,
    }
}

/// Total section loads (circulatory + velocity-level noncirculatory) in frame R (§4.1–§4.3).
pub fn section_loads<T: DualNum<Primitive = f64> + Copy>(
    kin: &SectionKinematics<T>,
    flight: &FlightState<T>,
    airfoil: &AirfoilSettings,
    consts: &AeroConstants,
) -> SectionLoads<T> {
    section_loads_at(kin, flight, flight.psi.sin_cos(), airfoil, consts)
}

/// [`section_loads`] with `(sinψ, cosψ)` of `flight.psi` given (`flight.psi.sin_cos()`, the
/// same values), so that a rotor force takes them once per azimuth instead of twice per point.
pub fn section_loads_at<T: DualNum<Primitive = f64> + Copy>(
    kin: &SectionKinematics<T>,
    flight: &FlightState<T>,
    sin_cos_psi: (T, T),
    airfoil: &AirfoilSettings,
    consts: &AeroConstants,
) -> SectionLoads<T> {
    let w_r = relative_wind(kin, flight, sin_cos_psi);
    let t = t_dr(kin.v_prime, kin.w_prime);
    let vel = velocities_from(&w_r, &t);
    // sin θ₁, cos θ₁ once for both parts (libm's sincos is a large part of a point's cost).
    let sc_theta = kin.theta.sin_cos();
    let mut d = circulatory_loads_at(&vel, kin.theta, sc_theta, kin.theta_dot, airfoil, consts);
    if airfoil.noncirculatory {
        let nc = noncirculatory_loads_at(kin, flight, sin_cos_psi, sc_theta, &vel, airfoil, consts);
        d.fy += nc.fy;
        d.fz += nc.fz;
        d.m += nc.m;
    }
    let f = [d.fx, d.fy, d.fz];
    let col = |j: usize| t[0][j] * f[0] + t[1][j] * f[1] + t[2][j] * f[2];
    SectionLoads {
        px: col(0),
        py: col(1),
        pz: col(2),
        q_phi: d.m,
    }
}
