//! Airfoil section coefficients (PHYSICS.md §4.2).
//!
//! * lift: C_l = a · f(α_e) / β_PG, with the lift law f of §4.2
//!   (default: f = α_e for |α_e| ≤ α_b, f = α_b sin2α_e / sin2α_b beyond; continuous at ±π/2),
//! * drag: C_d = C_d0 + d₁|α_e| + d₂ α_e²,
//! * moment about the aerodynamic centre: C_m,ac = C_m0,
//! * Prandtl–Glauert: β_PG = √(1 − min(M, 0.95)²), M = M_tip · U,
//! * reverse flow: for |α| > π/2 the airfoil is treated as symmetric with the flow arriving from
//!   the trailing edge, α_e = wrap(α ∓ π).
//!
//! Everything is generic over `T: DualNum<Primitive = f64> + Copy` so that dual numbers give exact tangents.

use num_dual::DualNum;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

use crate::spec::ValidationErrors;
use crate::units::DEG;

/// Lift law f(α_e) used in C_l = a f(α_e)/β (PHYSICS.md §4.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LiftLaw {
    /// f = α_e everywhere (discontinuous at |α_e| = π/2 in reverse flow: tests only).
    Linear,
    /// f = α_e up to α_b, then α_b sin2α_e / sin2α_b [PROJECT CHOICE, default].
    #[default]
    Blended,
    /// f = ½ sin2α_e everywhere.
    FlatPlate,
}

/// Airfoil coefficients and aerodynamic model switches (DESIGN.md §3.2 `aero`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AirfoilSettings {
    /// Lift-curve slope a (per rad). Paper: 5.73 [PAPER, Table 1].
    pub cl_alpha: f64,
    /// Profile drag C_d0. Paper: 0.0095.
    pub cd0: f64,
    /// Linear drag term d₁ (per rad). Paper: 0.
    pub cd1: f64,
    /// Quadratic drag term d₂ (per rad²). Paper: 0.2.
    pub cd2: f64,
    /// Moment coefficient about the AC, C_m0. Paper: 0.
    pub cm0: f64,
    /// Break angle α_b of the blended lift law (degrees).
    pub alpha_break_deg: f64,
    /// Lift law f(α_e).
    pub lift_law: LiftLaw,
    /// Prandtl–Glauert correction on/off.
    pub compressibility: bool,
    /// Reverse-flow model on/off (α_e branch, AC at the 3/4 chord, no pitch-rate term).
    /// Off: the loads are neglected where U_T < 0 (the classical "ignore the reverse-flow
    /// region" approximation of J80).
    pub reverse_flow: bool,
    /// Noncirculatory (apparent-mass) loads of §4.3 on/off.
    pub noncirculatory: bool,
    /// Hover tip Mach number M_tip = ΩR/a_sound. Paper: 0.58 (650 ft/s) [PAPER, Table 1].
    pub tip_mach: f64,
}

impl Default for AirfoilSettings {
    fn default() -> Self {
        Self {
            cl_alpha: 5.73,
            cd0: 0.0095,
            cd1: 0.0,
            cd2: 0.2,
            cm0: 0.0,
            alpha_break_deg: 15.0,
            lift_law: LiftLaw::Blended,
            compressibility: true,
            reverse_flow: true,
            noncirculatory: true,
            tip_mach: 0.58,
        }
    }
}

impl AirfoilSettings {
    /// Check physical ranges; paths are relative to the `aero` object.
    pub fn validate(&self) -> Result<(), ValidationErrors> {
        let mut e = ValidationErrors::new();
        let finite = [
            ("/cl_alpha", self.cl_alpha),
            ("/cd0", self.cd0),
            ("/cd1", self.cd1),
            ("/cd2", self.cd2),
            ("/cm0", self.cm0),
            ("/alpha_break_deg", self.alpha_break_deg),
            ("/tip_mach", self.tip_mach),
        ];
        for (p, v) in finite {
            if !v.is_finite() {
                e.push(p, "must be a finite number");
            }
        }
        if self.cl_alpha.is_nan() || self.cl_alpha <= 0.0 {
            e.push("/cl_alpha", "lift-curve slope must be positive (per rad)");
        }
        if self.cd0 < 0.0 {
            e.push("/cd0", "profile drag must be non-negative");
        }
        if !(0.0..45.0).contains(&self.alpha_break_deg) || self.alpha_break_deg == 0.0 {
            e.push(
                "/alpha_break_deg",
                "break angle must lie in (0, 45) degrees (sin 2α_b > 0)",
            );
        }
        if !(0.0..1.0).contains(&self.tip_mach) {
            e.push("/tip_mach", "tip Mach number must lie in [0, 1)");
        }
        e.into_result()
    }
}

/// Section coefficients at one station.
#[derive(Debug, Clone, Copy)]
pub struct Coefficients<T> {
    /// Effective angle of attack after the reverse-flow branch (rad).
    pub alpha_e: T,
    pub cl: T,
    pub cd: T,
    pub cm: T,
    /// True when the flow arrives from the trailing edge (|α| > π/2).
    pub reversed: bool,
}

/// Wrap an angle into (−π, π].
pub fn wrap_pi<T: DualNum<Primitive = f64> + Copy>(a: T) -> T {
    let two_pi = 2.0 * PI;
    let r = a.re();
    let k = ((r + PI) / two_pi).floor();
    let mut out = a - two_pi * k;
    // floor puts r = π at −π; move it to +π to honour the half-open interval.
    if out.re() <= -PI {
        out += two_pi;
    }
    out
}

/// Prandtl–Glauert factor β = √(1 − min(M, 0.95)²) for local speed ratio `u` (U/ΩR).
pub fn prandtl_glauert<T: DualNum<Primitive = f64> + Copy>(settings: &AirfoilSettings, u: T) -> T {
    if !settings.compressibility {
        return T::one();
    }
    let m = u * settings.tip_mach;
    if m.re() >= 0.95 {
        T::from(1.0 - 0.95 * 0.95).sqrt()
    } else {
        (T::one() - m * m).sqrt()
    }
}

/// The lift law f(α_e).
pub fn lift_law<T: DualNum<Primitive = f64> + Copy>(settings: &AirfoilSettings, alpha_e: T) -> T {
    match settings.lift_law {
        LiftLaw::Linear => alpha_e,
        LiftLaw::FlatPlate => (alpha_e * 2.0).sin() * 0.5,
        LiftLaw::Blended => {
            let ab = settings.alpha_break_deg * DEG;
            if alpha_e.re().abs() <= ab {
                alpha_e
            } else {
                (alpha_e * 2.0).sin() * (ab / (2.0 * ab).sin())
            }
        }
    }
}

/// dβ/dU of [`prandtl_glauert`] at speed ratio `u`, given β there (zero where β is frozen).
pub fn prandtl_glauert_slope<T: DualNum<Primitive = f64> + Copy>(
    settings: &AirfoilSettings,
    u: T,
    beta: T,
) -> T {
    if !settings.compressibility {
        return T::zero();
    }
    let m = u * settings.tip_mach;
    if m.re() >= 0.95 {
        T::zero()
    } else {
        // β = √(1 − M²), M = M_tip U  ⇒  dβ/dU = −M M_tip / β.
        -m * settings.tip_mach / beta
    }
}

/// df/dα_e of the lift law, on the same branches as [`lift_law`].
pub fn lift_law_slope<T: DualNum<Primitive = f64> + Copy>(
    settings: &AirfoilSettings,
    alpha_e: T,
) -> T {
    match settings.lift_law {
        LiftLaw::Linear => T::one(),
        LiftLaw::FlatPlate => (alpha_e * 2.0).cos(),
        LiftLaw::Blended => {
            let ab = settings.alpha_break_deg * DEG;
            if alpha_e.re().abs() <= ab {
                T::one()
            } else {
                (alpha_e * 2.0).cos() * (2.0 * ab / (2.0 * ab).sin())
            }
        }
    }
}

/// Partial derivatives of the coefficients (C_m is constant).
#[derive(Debug, Clone, Copy)]
pub struct CoefficientSlopes<T> {
    /// ∂C_l/∂α = a f′(α_e)/β (the reverse-flow branch shifts α by a constant).
    pub dcl_dalpha: T,
    /// ∂C_l/∂U = −C_l β′(U)/β (Prandtl–Glauert).
    pub dcl_du: T,
    /// ∂C_d/∂α = d₁ sgn α_e + 2 d₂ α_e.
    pub dcd_dalpha: T,
}

/// [`coefficients`] and their exact partial derivatives in α and U, for the hand-chained
/// tangents of [`super::strip_tangent`].
pub fn coefficients_with_slopes<T: DualNum<Primitive = f64> + Copy>(
    settings: &AirfoilSettings,
    alpha: T,
    u: T,
) -> (Coefficients<T>, CoefficientSlopes<T>) {
    let (co, beta) = coefficients_and_beta(settings, alpha, u);
    // The sign follows num-dual's |·| (positive for +0), so the slopes match a dual evaluation.
    let d1 = if co.alpha_e.re().is_sign_positive() {
        settings.cd1
    } else {
        -settings.cd1
    };
    let slopes = CoefficientSlopes {
        dcl_dalpha: lift_law_slope(settings, co.alpha_e) * settings.cl_alpha / beta,
        dcl_du: -co.cl * prandtl_glauert_slope(settings, u, beta) / beta,
        dcd_dalpha: co.alpha_e * (2.0 * settings.cd2) + d1,
    };
    (co, slopes)
}

/// Coefficients at geometric angle of attack `alpha` (already wrapped to (−π, π]) and local
/// speed ratio `u` (for the Mach number).
pub fn coefficients<T: DualNum<Primitive = f64> + Copy>(
    settings: &AirfoilSettings,
    alpha: T,
    u: T,
) -> Coefficients<T> {
    coefficients_and_beta(settings, alpha, u).0
}

/// The coefficients and the Prandtl–Glauert factor β they were computed with.
fn coefficients_and_beta<T: DualNum<Primitive = f64> + Copy>(
    settings: &AirfoilSettings,
    alpha: T,
    u: T,
) -> (Coefficients<T>, T) {
    let half_pi = 0.5 * PI;
    let a_re = alpha.re();
    let (alpha_e, reversed) = if a_re < -half_pi {
        (wrap_pi(alpha + PI), true)
    } else if a_re > half_pi {
        (wrap_pi(alpha - PI), true)
    } else {
        (alpha, false)
    };
    let beta = prandtl_glauert(settings, u);
    let cl = lift_law(settings, alpha_e) * settings.cl_alpha / beta;
    let cd = alpha_e.abs() * settings.cd1 + alpha_e * alpha_e * settings.cd2 + settings.cd0;
    (
        Coefficients {
            alpha_e,
            cl,
            cd,
            cm: T::from(settings.cm0),
            reversed,
        },
        beta,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blended_law_is_continuous_at_break_and_vanishes_at_90deg() {
        // Closed form: f(α_b) = α_b on both branches; f(π/2) = α_b sin π / sin 2α_b = 0.
        let s = AirfoilSettings::default();
        let ab = 15.0 * DEG;
        let below = lift_law(&s, ab - 1e-12);
        let above = lift_law(&s, ab + 1e-12);
        assert!((below - above).abs() < 1e-10);
        assert!(lift_law(&s, 0.5 * PI).abs() < 1e-15);
    }

    #[test]
    fn reverse_flow_branch_maps_to_small_angle() {
        // α = π − 0.1 (flow from the trailing edge, nose-down 0.1 w.r.t. reversed chord)
        // → α_e = −0.1 exactly (branch of §4.2).
        let s = AirfoilSettings {
            compressibility: false,
            ..Default::default()
        };
        let c = coefficients(&s, PI - 0.1, 0.5);
        assert!(c.reversed);
        assert!((c.alpha_e + 0.1).abs() < 1e-14);
        assert!((c.cl - 5.73 * -0.1).abs() < 1e-12);
        assert!((c.cd - (0.0095 + 0.2 * 0.01)).abs() < 1e-14);
    }

    #[test]
    fn prandtl_glauert_caps_mach() {
        // β(M = 0.58·0.5 = 0.29) = √(1 − 0.29²); above M = 0.95 it is frozen at √(1 − 0.95²).
        let s = AirfoilSettings::default();
        assert!((prandtl_glauert(&s, 0.5) - (1.0f64 - 0.29 * 0.29).sqrt()).abs() < 1e-15);
        assert!((prandtl_glauert(&s, 3.0) - (1.0f64 - 0.9025).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn validation_names_fields() {
        let s = AirfoilSettings {
            cl_alpha: -1.0,
            tip_mach: 1.2,
            ..Default::default()
        };
        let e = s.validate().unwrap_err();
        let paths: Vec<_> = e.errors.iter().map(|f| f.path.as_str()).collect();
        assert!(paths.contains(&"/cl_alpha") && paths.contains(&"/tip_mach"));
    }
}
