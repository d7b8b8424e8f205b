//! Modified Newton iteration for the coupled trim (PHYSICS.md §7.3).
//!
//! x ← x − β J⁻¹ r(x), with J = ∂r/∂x by forward differences of the full coupled analysis
//! (each column re-solves the periodic response), computed at the first iteration and then
//! corrected by Broyden's rank-one update. The iteration is bounded; a trim that does not
//! converge is a typed error carrying the last residuals. The Jacobian is for driving the
//! iteration only: implicit sensitivities need the consistent one (§9.3).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Settings of the trim iteration (documented defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrimSettings {
    /// Converged when max |r_i| < tolerance (forces / W, moments / W·R).
    pub tolerance: f64,
    pub max_iterations: usize,
    /// Relaxation β of the Newton step.
    pub relaxation: f64,
    /// Forward-difference perturbation of each trim variable, degrees.
    pub perturbation_deg: f64,
    /// Recompute the finite-difference Jacobian every iteration instead of Broyden updates
    /// (coupled method: rebuild the FET factorization and the tangents every sweep).
    pub full_newton: bool,
    /// Coupled method, cold starts [PROJECT CHOICE]: the sweeps step on the coarse trim residual
    /// (the quadrature the trim Jacobian S is built from, [`super::coupled`]) while its max norm
    /// is above this (and above `tolerance`), then on the full one; convergence is always
    /// tested on the full residual. `null`: the full residual at every sweep.
    pub coarse_residual_above: Option<f64>,
    /// How the response and the trim are iterated [PROJECT CHOICE]: `coupled` (default, one
    /// response chord step per trim step, [`super::coupled`]) or `nested` (a converged response
    /// at every trim evaluation, this module). Both solve the same equations.
    pub method: TrimMethod,
    /// When the trim fails, try the other scheme and then the coupled one damped (relaxation
    /// 0.5, no coarse phase) from a cold start before the analysis fails (default true).
    pub fallback: bool,
}

/// The trim iteration scheme ([`TrimSettings::method`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrimMethod {
    #[default]
    Coupled,
    Nested,
}

impl TrimMethod {
    pub fn as_str(self) -> &'static str {
        match self {
            TrimMethod::Coupled => "coupled",
            TrimMethod::Nested => "nested",
        }
    }
}

impl Default for TrimSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-6,
            max_iterations: 30,
            relaxation: 1.0,
            perturbation_deg: 0.1,
            full_newton: false,
            coarse_residual_above: Some(1e-3),
            method: TrimMethod::Coupled,
            fallback: true,
        }
    }
}

impl TrimSettings {
    /// The settings' ranges; an out-of-range field is returned with its name and the rule.
    pub fn validate(&self) -> Result<(), InvalidTrimSetting> {
        let bad =
            |field: &'static str, reason: &'static str| Err(InvalidTrimSetting { field, reason });
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return bad("tolerance", "must be finite and positive");
        }
        if self.max_iterations == 0 || self.max_iterations > 1000 {
            return bad("max_iterations", "must lie in 1..=1000");
        }
        if !(self.relaxation.is_finite() && self.relaxation > 0.0 && self.relaxation <= 1.0) {
            return bad("relaxation", "must lie in (0, 1]");
        }
        if !(self.perturbation_deg.is_finite()
            && self.perturbation_deg > 0.0
            && self.perturbation_deg <= 5.0)
        {
            return bad("perturbation_deg", "must lie in (0, 5] degrees");
        }
        if let Some(above) = self.coarse_residual_above {
            // Below the tolerance it acts as the tolerance: the coarse phase ends there.
            if !(above.is_finite() && above > 0.0) {
                return bad(
                    "coarse_residual_above",
                    "must be finite and positive, or null",
                );
            }
        }
        Ok(())
    }
}

/// A trim setting out of its range ([`TrimSettings::validate`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("trim setting `{field}` {reason}")]
pub struct InvalidTrimSetting {
    pub field: &'static str,
    pub reason: &'static str,
}

/// What the trim reports beside the solution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrimInfo {
    pub iterations: usize,
    /// Analyses run (residual evaluations, including Jacobian columns).
    pub evaluations: usize,
    pub residual: Vec<f64>,
}

/// Failure of the trim.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrimError<E> {
    #[error("trim did not converge in {iterations} iterations; last residuals {residual:?}")]
    NotConverged {
        iterations: usize,
        residual: Vec<f64>,
        variables: Vec<f64>,
    },
    #[error("trim Jacobian is singular at iteration {iteration}")]
    SingularJacobian { iteration: usize },
    #[error("trim residual is not finite at iteration {iteration}: {residual:?}")]
    NonFinite {
        iteration: usize,
        residual: Vec<f64>,
    },
    #[error(transparent)]
    Analysis(E),
    /// The analysis failed inside the coupled sweeps ([`super::coupled`]): the sweep, the last
    /// trim residuals evaluated before it (empty before the first) and the trim unknowns there.
    #[error("analysis failed at trim sweep {iteration} (last residuals {residual:?}): {error}")]
    AnalysisFailed {
        iteration: usize,
        residual: Vec<f64>,
        variables: Vec<f64>,
        error: E,
    },
}

fn max_abs(r: &DVector<f64>) -> f64 {
    r.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// Solve r(x) = 0 from `x0` (any dimension: the five trim variables, plus the inflow when it is
/// solved together with them). `residual` runs the coupled analysis at x (it may keep its own
/// warm-start state between calls) and must return as many residuals as unknowns.
pub fn solve<E>(
    residual: impl FnMut(&[f64]) -> Result<Vec<f64>, E>,
    x0: &[f64],
    settings: &TrimSettings,
) -> Result<(Vec<f64>, TrimInfo), TrimError<E>> {
    solve_with_jacobian(residual, x0, settings, None)
}

/// [`solve`] starting from a known Jacobian ∂r/∂x at (or near) `x0` — e.g. the exact trim
/// Jacobian of a neighbouring design in an optimization — instead of building one by forward
/// differences (n analyses). Broyden updates follow as usual; `full_newton` ignores it.
pub fn solve_with_jacobian<E>(
    mut residual: impl FnMut(&[f64]) -> Result<Vec<f64>, E>,
    x0: &[f64],
    settings: &TrimSettings,
    initial_jacobian: Option<DMatrix<f64>>,
) -> Result<(Vec<f64>, TrimInfo), TrimError<E>> {
    let n = x0.len();
    let h = settings.perturbation_deg.to_radians();
    let mut x = DVector::from_column_slice(x0);
    let mut evaluations = 0usize;
    let mut eval = |x: &DVector<f64>, iteration: usize| -> Result<DVector<f64>, TrimError<E>> {
        let r = residual(x.as_slice()).map_err(TrimError::Analysis)?;
        if r.len() != n || r.iter().any(|v| !v.is_finite()) {
            return Err(TrimError::NonFinite {
                iteration,
                residual: r,
            });
        }
        Ok(DVector::from_vec(r))
    };
    let mut r = eval(&x, 0)?;
    evaluations += 1;
    let mut jac: Option<DMatrix<f64>> = initial_jacobian.filter(|j| {
        j.shape() == (n, n) && j.iter().all(|v| v.is_finite()) && !settings.full_newton
    });
    for iteration in 0..settings.max_iterations {
        if max_abs(&r) < settings.tolerance {
            let info = TrimInfo {
                iterations: iteration,
                evaluations,
                residual: r.as_slice().to_vec(),
            };
            return Ok((x.as_slice().to_vec(), info));
        }
        let j = match jac.take().filter(|_| !settings.full_newton) {
            Some(j) => j,
            None => {
                let mut j = DMatrix::zeros(n, n);
                for k in 0..n {
                    let mut xp = x.clone();
                    xp[k] += h;
                    let rp = eval(&xp, iteration)?;
                    evaluations += 1;
                    j.set_column(k, &((rp - &r) / h));
                }
                j
            }
        };
        let step = j
            .clone()
            .lu()
            .solve(&(-&r))
            .ok_or(TrimError::SingularJacobian { iteration })?
            * settings.relaxation;
        let x_new = &x + &step;
        let r_new = eval(&x_new, iteration + 1)?;
        evaluations += 1;
        // Broyden's "good" update: J += (Δr − J Δx) Δxᵀ / (Δxᵀ Δx).
        let dx = &x_new - &x;
        let denom = dx.dot(&dx);
        let mut j_next = j;
        if denom > 0.0 {
            let corr = (&r_new - &r - &j_next * &dx) * dx.transpose() / denom;
            j_next += corr;
        }
        jac = Some(j_next);
        x = x_new;
        r = r_new;
    }
    if max_abs(&r) < settings.tolerance {
        let info = TrimInfo {
            iterations: settings.max_iterations,
            evaluations,
            residual: r.as_slice().to_vec(),
        };
        return Ok((x.as_slice().to_vec(), info));
    }
    Err(TrimError::NotConverged {
        iterations: settings.max_iterations,
        residual: r.as_slice().to_vec(),
        variables: x.as_slice().to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth nonlinear 5×5 system with the known root x* = (0.1, −0.02, 0.03, 0.05, 0.01):
    /// the iteration must find it to the tolerance (closed form).
    #[test]
    fn converges_on_nonlinear_system() {
        let xs = [0.1, -0.02, 0.03, 0.05, 0.01];
        let f = |a: &[f64]| -> Result<Vec<f64>, ()> {
            let mut r = vec![0.0; 5];
            for i in 0..5 {
                let d = a[i] - xs[i];
                r[i] = 2.0 * d + 0.5 * d * d + 0.3 * (a[(i + 1) % 5] - xs[(i + 1) % 5]);
            }
            Ok(r)
        };
        let (x, info) = solve(f, &[0.0; 5], &TrimSettings::default()).unwrap();
        for (a, b) in x.iter().zip(xs) {
            assert!((a - b).abs() < 1e-6);
        }
        assert!(info.iterations < 15, "{info:?}");
    }

    /// A system without a root (r = x² + 1) ends in NotConverged with its last residuals,
    /// after the bounded number of iterations — never a hang.
    #[test]
    fn reports_non_convergence() {
        let f = |x: &[f64]| -> Result<Vec<f64>, ()> { Ok(x.iter().map(|v| v * v + 1.0).collect()) };
        let settings = TrimSettings {
            max_iterations: 5,
            ..Default::default()
        };
        match solve(f, &[0.3; 5], &settings) {
            Err(TrimError::NotConverged {
                iterations,
                residual,
                ..
            }) => {
                assert_eq!(iterations, 5);
                assert!(residual.iter().all(|r| *r >= 1.0));
            }
            Err(TrimError::SingularJacobian { .. }) => {}
            other => panic!("expected failure, got {other:?}"),
        }
    }
}
