//! Inflow: Glauert momentum inflow and the Drees linear distribution (PHYSICS.md §4.4).
//!
//! Glauert: λ = μ tanα_s + C_T / (2√(μ² + λ²)), solved by Newton on
//! f(λ) = λ − μ tanα_s − C_T/(2√(μ²+λ²)), f′ = 1 + C_T λ/(2(μ²+λ²)^{3/2}), from √(C_T/2).
//!
//! Drees [D49]: λ(x, ψ) = μ tanα_s + λ_i [1 + k_x x cosψ + k_y x sinψ] (induced-only form, the
//! project default) or λ [1 + k_x x cosψ + k_y x sinψ] (total form), with χ = atan(μ/λ),
//! k_x = (4/3)(1 − cosχ − 1.8μ²)/sinχ, k_y = −2μ.

use crate::scalar::Scalar;
use serde::{Deserialize, Serialize};

/// Which inflow distribution to use (DESIGN.md §3.2 `inflow.model`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum InflowModel {
    /// λ(x, ψ) = λ (Glauert value, uniform over the disk).
    Uniform,
    /// Drees linear inflow; `induced_only` applies the bracket to λ_i only [PROJECT CHOICE].
    Drees {
        #[serde(default = "default_true")]
        induced_only: bool,
    },
}

fn default_true() -> bool {
    true
}

impl Default for InflowModel {
    fn default() -> Self {
        InflowModel::Drees { induced_only: true }
    }
}

/// Failure of the Glauert Newton iteration or bad flight inputs.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InflowError {
    #[error(
        "Glauert inflow Newton did not converge in {iterations} iterations (|f| = {residual:e})"
    )]
    NotConverged { iterations: usize, residual: f64 },
    #[error("invalid inflow input {field} = {value}: {reason}")]
    InvalidInput {
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
}

/// Converged Glauert momentum inflow.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GlauertInflow {
    /// Total inflow ratio λ (positive down through the disk).
    pub lambda: f64,
    /// Induced part λ_i = λ − μ tanα_s.
    pub lambda_i: f64,
    /// Wake skew angle χ = atan(μ/λ) from the disk normal (rad).
    pub chi: f64,
    /// Newton iterations used.
    pub iterations: usize,
}

/// Newton tolerance on |Δλ| (λ ~ 0.01–0.06, so this is machine-level).
const GLAUERT_TOL: f64 = 1e-14;
const GLAUERT_MAX_ITER: usize = 50;

/// Solve the Glauert momentum equation for advance ratio `mu` = V cosα_s/(ΩR), forward shaft
/// tilt `alpha_s` (rad, nose-down positive) and thrust coefficient `ct`.
pub fn glauert_inflow(mu: f64, alpha_s: f64, ct: f64) -> Result<GlauertInflow, InflowError> {
    if !(mu.is_finite() && mu >= 0.0) {
        return Err(InflowError::InvalidInput {
            field: "mu",
            value: mu,
            reason: "advance ratio must be finite and non-negative",
        });
    }
    if !(ct.is_finite() && ct > 0.0) {
        return Err(InflowError::InvalidInput {
            field: "ct",
            value: ct,
            reason: "thrust coefficient must be finite and positive (momentum theory)",
        });
    }
    if !(alpha_s.is_finite() && alpha_s.abs() < 0.5 * std::f64::consts::PI) {
        return Err(InflowError::InvalidInput {
            field: "alpha_s",
            value: alpha_s,
            reason: "shaft tilt must be finite and within ±90°",
        });
    }
    let climb = mu * alpha_s.tan();
    let mut lambda = (0.5 * ct).sqrt();
    let f = |l: f64| l - climb - ct / (2.0 * (mu * mu + l * l).sqrt());
    for it in 1..=GLAUERT_MAX_ITER {
        let r2 = mu * mu + lambda * lambda;
        let fv = f(lambda);
        let fp = 1.0 + ct * lambda / (2.0 * r2 * r2.sqrt());
        let mut step = -fv / fp;
        // Hover with climb < 0 can drive λ through 0 where f′ → 1 + C_T λ/(2|λ|³) is singular;
        // limit the step so λ never falls below half its value (a damped Newton, still quadratic
        // once close).
        if lambda > 0.0 && lambda + step < 0.5 * lambda && mu < 1e-3 {
            step = -0.5 * lambda;
        }
        lambda += step;
        if !lambda.is_finite() {
            break;
        }
        if step.abs() < GLAUERT_TOL {
            let lambda_i = lambda - climb;
            return Ok(GlauertInflow {
                lambda,
                lambda_i,
                chi: mu.atan2(lambda),
                iterations: it,
            });
        }
    }
    Err(InflowError::NotConverged {
        iterations: GLAUERT_MAX_ITER,
        residual: f(lambda).abs(),
    })
}

/// Drees coefficients (k_x, k_y) for advance ratio μ and total inflow λ (χ = atan(μ/λ)).
/// In hover (μ = 0) χ = 0 and the limit k_x → 0 is used.
/// Generic in λ (a dual λ carries dk_x/dλ).
pub fn drees_coefficients<T: Scalar>(mu: f64, lambda: T) -> (T, T) {
    let chi = T::from(mu).atan2(lambda);
    let s = chi.sin();
    let kx = if s.value().abs() < 1e-12 {
        T::zero()
    } else {
        (-chi.cos() + 1.0 - 1.8 * mu * mu) / s * (4.0 / 3.0)
    };
    (kx, T::from(-2.0 * mu))
}

/// The inflow field over the disk, ready for evaluation at (x, ψ). Generic so that a dual
/// (α_s, λ) carries the inflow's derivatives into the loads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InflowField<T: Scalar = f64> {
    pub model: InflowModel,
    pub mu: f64,
    /// μ tanα_s, the free-stream part of λ.
    pub climb: T,
    pub lambda: T,
    pub lambda_i: T,
    pub kx: T,
    pub ky: T,
}

impl InflowField {
    /// Build the field from a converged Glauert solution.
    pub fn new(model: InflowModel, mu: f64, alpha_s: f64, glauert: &GlauertInflow) -> Self {
        let (kx, ky) = drees_coefficients(mu, glauert.lambda);
        Self {
            model,
            mu,
            climb: mu * alpha_s.tan(),
            lambda: glauert.lambda,
            lambda_i: glauert.lambda_i,
            kx,
            ky,
        }
    }

    /// Solve Glauert and build the field in one step.
    pub fn solve(model: InflowModel, mu: f64, alpha_s: f64, ct: f64) -> Result<Self, InflowError> {
        let g = glauert_inflow(mu, alpha_s, ct)?;
        Ok(Self::new(model, mu, alpha_s, &g))
    }
}

impl<T: Scalar> InflowField<T> {
    /// The field for a given total inflow ratio λ (a trim unknown) and shaft tilt α_s:
    /// λ_i = λ − μ tanα_s, χ = atan(μ/λ).
    pub fn from_total(model: InflowModel, mu: f64, alpha_s: T, lambda: T) -> Self {
        let climb = alpha_s.tan() * mu;
        let (kx, ky) = drees_coefficients(mu, lambda);
        Self {
            model,
            mu,
            climb,
            lambda,
            lambda_i: lambda - climb,
            kx,
            ky,
        }
    }

    /// Amplitude multiplying the Drees bracket (λ_i or λ) and the constant part outside it.
    fn split(&self) -> (T, T) {
        match self.model {
            InflowModel::Uniform => (self.lambda, T::zero()),
            InflowModel::Drees { induced_only: true } => (self.lambda_i, self.climb),
            InflowModel::Drees {
                induced_only: false,
            } => (self.lambda, T::zero()),
        }
    }

    fn gradients(&self) -> (T, T) {
        match self.model {
            InflowModel::Uniform => (T::zero(), T::zero()),
            InflowModel::Drees { .. } => (self.kx, self.ky),
        }
    }

    /// λ(x, ψ).
    pub fn lambda_at(&self, x: f64, psi: f64) -> T {
        let (amp, base) = self.split();
        let (kx, ky) = self.gradients();
        let (s, c) = psi.sin_cos();
        (kx * (x * c) + ky * (x * s) + 1.0) * amp + base
    }

    /// ∂λ/∂ψ at (x, ψ) = amp · x (−k_x sinψ + k_y cosψ).
    pub fn dlambda_dpsi(&self, x: f64, psi: f64) -> T {
        let (amp, _) = self.split();
        let (kx, ky) = self.gradients();
        let (s, c) = psi.sin_cos();
        (ky * c - kx * s) * amp * x
    }

    /// λ(x, ψ) and ∂λ/∂ψ together from a precomputed `(sinψ, cosψ)` (`psi.sin_cos()`), so a
    /// caller evaluating many span points at one azimuth computes it once. Same operations as
    /// [`Self::lambda_at`] and [`Self::dlambda_dpsi`], so the results are identical.
    pub fn lambda_and_rate(&self, x: f64, sin_cos: (f64, f64)) -> (T, T) {
        let (amp, base) = self.split();
        let (kx, ky) = self.gradients();
        let (s, c) = sin_cos;
        (
            (kx * (x * c) + ky * (x * s) + 1.0) * amp + base,
            (ky * c - kx * s) * amp * x,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_inflow_is_sqrt_ct_over_two() {
        // Closed form λ_h = √(C_T/2) (PHYSICS.md T4.4): 0.05916 at C_T = 0.007.
        let g = glauert_inflow(0.0, 0.0, 0.007).unwrap();
        assert!((g.lambda - (0.0035f64).sqrt()).abs() < 1e-13);
    }

    /// `lambda_and_rate` with `psi.sin_cos()` against `lambda_at` and `dlambda_dpsi`
    /// (reference): bitwise equal for all three models, f64 and Dual64, over x and ψ.
    #[test]
    fn lambda_and_rate_matches_separate_calls() {
        use num_dual::Dual64;
        let models = [
            InflowModel::Uniform,
            InflowModel::Drees { induced_only: true },
            InflowModel::Drees {
                induced_only: false,
            },
        ];
        for model in models {
            let f = InflowField::solve(model, 0.3, 0.05, 0.007).unwrap();
            let fd = InflowField::<Dual64>::from_total(
                model,
                0.3,
                Dual64::new(0.05, 0.2),
                Dual64::new(0.04, -0.1),
            );
            for k in 0..=40 {
                let psi = -1.0 + 0.37 * k as f64;
                for x in [0.0, 0.2, 0.55, 1.0] {
                    let sc = psi.sin_cos();
                    let (l, r) = f.lambda_and_rate(x, sc);
                    assert_eq!(l.to_bits(), f.lambda_at(x, psi).to_bits());
                    assert_eq!(r.to_bits(), f.dlambda_dpsi(x, psi).to_bits());
                    let bits = |d: Dual64| (d.re.to_bits(), d.eps.to_bits());
                    let (l, r) = fd.lambda_and_rate(x, sc);
                    assert_eq!(bits(l), bits(fd.lambda_at(x, psi)));
                    assert_eq!(bits(r), bits(fd.dlambda_dpsi(x, psi)));
                }
            }
        }
    }

    #[test]
    fn bad_input_is_typed_error() {
        assert!(matches!(
            glauert_inflow(0.3, 0.05, -0.01),
            Err(InflowError::InvalidInput { field: "ct", .. })
        ));
        assert!(matches!(
            glauert_inflow(f64::NAN, 0.05, 0.007),
            Err(InflowError::InvalidInput { field: "mu", .. })
        ));
    }
}
