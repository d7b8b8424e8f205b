//! Vehicle equilibrium in level, unaccelerated flight (PHYSICS.md §7.1–7.2, §7.4).
//!
//! Unknowns x = (θ₀, θ_1c, θ_1s, α_s, φ_s); the rotor's steady (0/rev) hub loads F^H₀, M^H₀ in
//! hub axes (X aft, Y starboard, Z up along the shaft; moments about the hub centre), the
//! fuselage drag D_f = ½ρV²f acting aft through the CG, and the weight W:
//!
//! ```text
//! forces  (wind axes):  R_WH F^H₀ + (D_f, 0, 0) + (0, 0, −W) = 0,   R_WH = R_Y(−α_s) R_X(−φ_s)
//! moments (hub axes):   M^H₀ + r_h × F^H₀ = 0  (roll, pitch),       r_h = (−x_cg, 0, h)
//! ```
//!
//! Loads are in the UMARC units of §0.2 (forces / m₀Ω²R², moments / m₀Ω²R³). C_T-type
//! coefficients convert with T̄ = π γ C_T / (3 a c̄), because ρR/m₀ = γ/(3 a c).

use crate::loads::HubComponents;
use serde::{Deserialize, Serialize};

/// The trim unknowns (radians).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TrimVariables {
    /// Collective pitch θ₀.
    pub theta0: f64,
    /// Lateral cyclic θ_1c (pitch ∝ cosψ).
    pub theta1c: f64,
    /// Longitudinal cyclic θ_1s (pitch ∝ sinψ).
    pub theta1s: f64,
    /// Forward shaft tilt α_s (positive nose down).
    pub alpha_s: f64,
    /// Lateral shaft tilt φ_s (positive to starboard, the advancing side).
    pub phi_s: f64,
}

impl TrimVariables {
    pub fn to_array(&self) -> [f64; 5] {
        [
            self.theta0,
            self.theta1c,
            self.theta1s,
            self.alpha_s,
            self.phi_s,
        ]
    }
    pub fn from_array(a: [f64; 5]) -> Self {
        Self {
            theta0: a[0],
            theta1c: a[1],
            theta1s: a[2],
            alpha_s: a[3],
            phi_s: a[4],
        }
    }
    /// Control pitch θ_c(ψ) = θ₀ + θ_1c cosψ + θ_1s sinψ.
    pub fn control_pitch(&self, psi: f64) -> f64 {
        self.theta0 + self.theta1c * psi.cos() + self.theta1s * psi.sin()
    }
    /// dθ_c/dψ.
    pub fn control_pitch_rate(&self, psi: f64) -> f64 {
        -self.theta1c * psi.sin() + self.theta1s * psi.cos()
    }
    /// d²θ_c/dψ².
    pub fn control_pitch_acceleration(&self, psi: f64) -> f64 {
        -self.theta1c * psi.cos() - self.theta1s * psi.sin()
    }
}

/// The vehicle and rotor data the equilibrium needs (nondimensional).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Vehicle {
    /// Weight coefficient C_W = W/(ρA(ΩR)²) (= the target C_T).
    pub weight_coefficient: f64,
    /// Fuselage equivalent flat-plate area over disk area, f/A.
    pub flat_plate_area_ratio: f64,
    /// Hub height above the CG along the shaft, h/R.
    pub hub_height: f64,
    /// CG position aft of the shaft, x_cg/R.
    pub cg_aft: f64,
    /// Advance ratio μ.
    pub advance_ratio: f64,
    /// Lock number γ, lift-curve slope a, chord c/R: together they convert C_T to m₀Ω²R² units.
    pub lock_number: f64,
    pub lift_slope: f64,
    pub chord_over_radius: f64,
}

impl Vehicle {
    /// Factor k with T̄ = k · C_T (rotor force in m₀Ω²R² units from a thrust-type coefficient).
    pub fn coefficient_to_load(&self) -> f64 {
        std::f64::consts::PI * self.lock_number / (3.0 * self.lift_slope * self.chord_over_radius)
    }
    /// Weight in m₀Ω²R² units.
    pub fn weight(&self) -> f64 {
        self.coefficient_to_load() * self.weight_coefficient
    }
    /// Fuselage drag in m₀Ω²R² units: D_f/(ρA(ΩR)²) = ½ μ² f/A.
    pub fn fuselage_drag(&self) -> f64 {
        self.coefficient_to_load() * 0.5 * self.advance_ratio.powi(2) * self.flat_plate_area_ratio
    }
}

/// R_WH v for v in hub axes (§7.1).
pub fn hub_to_wind<T: crate::scalar::Scalar>(alpha_s: T, phi_s: T, v: [T; 3]) -> [T; 3] {
    let (sa, ca) = alpha_s.sin_cos();
    let (sp, cp) = phi_s.sin_cos();
    // R_X(−φ): (x, y cosφ + z sinφ, −y sinφ + z cosφ)
    let y1 = v[1] * cp + v[2] * sp;
    let z1 = -v[1] * sp + v[2] * cp;
    // R_Y(−α): (x cosα − z sinα, y, x sinα + z cosα)
    [v[0] * ca - z1 * sa, y1, v[0] * sa + z1 * ca]
}

/// The five equilibrium residuals, forces divided by W and moments by W·R:
/// [ΣF_X, ΣF_Y, ΣF_Z (wind axes), ΣM_X, ΣM_Y (hub axes)].
pub fn residual(steady: &HubComponents, x: &TrimVariables, vehicle: &Vehicle) -> [f64; 5] {
    residual_generic(&steady.to_array(), x.alpha_s, x.phi_s, vehicle)
}

/// [`residual`] in the generic scalar, for steady hub loads [F_x, F_y, F_z, M_x, M_y, M_z] and
/// shaft tilts (α_s, φ_s): dual inputs give its exact partial derivatives.
pub fn residual_generic<T: crate::scalar::Scalar>(
    steady: &[T; 6],
    alpha_s: T,
    phi_s: T,
    vehicle: &Vehicle,
) -> [T; 5] {
    let w = vehicle.weight();
    let [fx, fy, fz, mx, my, _] = *steady;
    let f_w = hub_to_wind(alpha_s, phi_s, [fx, fy, fz]);
    let d = vehicle.fuselage_drag();
    let h = vehicle.hub_height;
    let xcg = vehicle.cg_aft;
    let roll = mx - fy * h;
    let pitch = my + fx * h + fz * xcg;
    [
        (f_w[0] + d) / w,
        f_w[1] / w,
        (f_w[2] - w) / w,
        roll / w,
        pitch / w,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vehicle() -> Vehicle {
        Vehicle {
            weight_coefficient: 0.007,
            flat_plate_area_ratio: 0.01,
            hub_height: 0.2,
            cg_aft: 0.0,
            advance_ratio: 0.3,
            lock_number: 6.34,
            lift_slope: 5.73,
            chord_over_radius: 0.08,
        }
    }

    /// §7.1 check: the shaft axis in wind axes is (−sinα cosφ, sinφ, cosα cosφ).
    #[test]
    fn shaft_axis_in_wind_axes() {
        let (a, p) = (0.07, -0.03);
        let n = hub_to_wind(a, p, [0.0, 0.0, 1.0]);
        let e = [-a.sin() * p.cos(), p.sin(), a.cos() * p.cos()];
        for i in 0..3 {
            assert!((n[i] - e[i]).abs() < 1e-15);
        }
    }

    /// T7.1 (PHYSICS.md §7.5): a thrust along the shaft with no H-force balances the drag at
    /// α_s = atan(D_f/W) = 3.68° for f/A = 0.01, μ = 0.3, C_W = 0.007 (closed form, 1e-12).
    #[test]
    fn drag_only_shaft_tilt() {
        let v = vehicle();
        let alpha = (v.fuselage_drag() / v.weight()).atan();
        assert!(
            (alpha.to_degrees() - 3.678).abs() < 1e-3,
            "{}",
            alpha.to_degrees()
        );
        let t = v.weight().hypot(v.fuselage_drag());
        let steady = HubComponents::from_array([0.0, 0.0, t, 0.0, 0.0, 0.0]);
        let x = TrimVariables {
            alpha_s: alpha,
            ..Default::default()
        };
        let r = residual(&steady, &x, &v);
        assert!(r.iter().all(|r| r.abs() < 1e-12), "{r:?}");
    }

    /// §0.2: C_T = T̄ · 3ac̄/(πγ); for Table 1 W̄ = π·6.34·0.007/(3·5.73·0.08) = 0.10138.
    #[test]
    fn weight_in_umarc_units() {
        let v = vehicle();
        assert!((v.weight() - 0.101_384_44).abs() < 1e-8, "{}", v.weight());
    }
}
