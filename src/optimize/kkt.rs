//! The Kuhn–Tucker conditions of the true problem, checked at a design with its true gradients
//! (Nocedal & Wright, Numerical Optimization, 2nd ed., Thm 12.1):
//!
//! ```text
//!     ∇J + Σ_{j ∈ A} λ_j ∇g_j + Σ_{i at x_U} μ_i e_i − Σ_{i at x_L} ν_i e_i = 0,    λ, μ, ν ≥ 0
//!     g_j ≤ ε_feas for every j
//! ```
//!
//! A is the set of constraints within `active_tolerance` of zero (g_j ≥ −ε_act). The
//! multipliers are the non-negative least-squares fit of the stationarity equation
//! ([`super::nnls`]); what is left over is the residual, the steepest first-order decrease of J
//! per unit step that the active constraints and bounds do not block. It is reported in design
//! units and relative to the objective's scale, so that "converged" means one thing for every
//! problem: moving one unit (one degree) in the best feasible direction would lower J by less
//! than `tolerance` of its scale.
//!
//! Complementary slackness, λ_j g_j = 0, is checked too: a constraint with slack cannot hold a
//! multiplier. `complementarity` = max_j λ_j |g_j| / scale is the relative decrease of J a
//! multiplier claims but the slack does not justify; a design where near-active constraints
//! (g = −3e-4, say) would balance the gradient is not a Kuhn–Tucker point (the premature stop
//! of a method that treats a band of constraints as active).

use super::nnls::nnls;
use super::problem::{DesignSpace, Evaluation};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Tolerances of the check.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KktSettings {
    /// Constraints with g ≥ −this count as active [1e-3].
    pub active_tolerance: f64,
    /// A design is feasible when every g ≤ this.
    pub feasibility_tolerance: f64,
    /// Largest relative residual (per unit of the design variables) of a converged design
    /// [1e-4].
    pub tolerance: f64,
}

impl Default for KktSettings {
    fn default() -> Self {
        Self {
            active_tolerance: 1e-3,
            feasibility_tolerance: 0.005,
            tolerance: 1e-4,
        }
    }
}

/// The result of the check at one design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KktReport {
    /// ‖∇J + Σ λ∇g ± bound terms‖∞ with the least-squares multipliers (J per design unit).
    pub residual: f64,
    /// `residual / objective_scale`: the relative decrease of J still available per unit step.
    pub relative_residual: f64,
    /// max_j λ_j |g_j| / objective_scale over the active constraints.
    pub complementarity: f64,
    /// The objective scale the residual is relative to (|J| at the start or here, the larger).
    pub objective_scale: f64,
    /// λ_j ≥ 0 of the active constraints, by name.
    pub multipliers: BTreeMap<String, f64>,
    /// Multipliers of the active bounds, by `name:lower` / `name:upper`.
    pub bound_multipliers: BTreeMap<String, f64>,
    pub max_constraint: f64,
    pub feasible: bool,
    /// Feasible, `relative_residual ≤ tolerance` and `complementarity ≤ tolerance`.
    pub satisfied: bool,
    pub tolerance: f64,
}

/// Is x_i on a bound (within 1e-9 of the bound's size)?
fn at_bound(x: f64, bound: f64) -> bool {
    bound.is_finite() && (x - bound).abs() <= 1e-9 * bound.abs().max(1.0)
}

/// Check the Kuhn–Tucker conditions of the true problem at `x` with its evaluation `e`.
pub fn check(
    e: &Evaluation,
    x: &[f64],
    space: &DesignSpace,
    objective_scale: f64,
    settings: &KktSettings,
) -> KktReport {
    let n = x.len();
    let mut columns: Vec<DVector<f64>> = Vec::new();
    let mut labels: Vec<(bool, String)> = Vec::new();
    for (j, g) in e.constraints.iter().enumerate() {
        if *g >= -settings.active_tolerance {
            columns.push(DVector::from_column_slice(&e.constraint_gradients[j]));
            labels.push((false, e.constraint_names[j].clone()));
        }
    }
    for i in 0..n {
        let name = &space.names[i];
        if at_bound(x[i], space.upper[i]) {
            let mut c = DVector::zeros(n);
            c[i] = 1.0;
            columns.push(c);
            labels.push((true, format!("{name}:upper")));
        }
        if at_bound(x[i], space.lower[i]) {
            let mut c = DVector::zeros(n);
            c[i] = -1.0;
            columns.push(c);
            labels.push((true, format!("{name}:lower")));
        }
    }
    let b = -DVector::from_column_slice(&e.objective_gradient);
    let (residual_vec, u) = if columns.is_empty() {
        (b.clone(), DVector::zeros(0))
    } else {
        let a = DMatrix::from_columns(&columns);
        let s = nnls(&a, &b);
        (s.residual, s.u)
    };
    let residual = residual_vec.amax();
    let mut multipliers = BTreeMap::new();
    let mut bound_multipliers = BTreeMap::new();
    let mut slack_claim = 0.0f64;
    for (k, (is_bound, label)) in labels.into_iter().enumerate() {
        if is_bound {
            bound_multipliers.insert(label, u[k]);
        } else {
            let j = e
                .constraint_names
                .iter()
                .position(|n| *n == label)
                .unwrap_or(0);
            slack_claim = slack_claim.max(u[k] * e.constraints[j].min(0.0).abs());
            multipliers.insert(label, u[k]);
        }
    }
    let scale = objective_scale.abs().max(e.objective.abs()).max(1e-300);
    let relative_residual = residual / scale;
    let complementarity = slack_claim / scale;
    let max_constraint = e.max_constraint();
    let feasible = max_constraint <= settings.feasibility_tolerance;
    KktReport {
        residual,
        relative_residual,
        complementarity,
        objective_scale: scale,
        multipliers,
        bound_multipliers,
        max_constraint,
        feasible,
        satisfied: feasible
            && relative_residual <= settings.tolerance
            && complementarity <= settings.tolerance,
        tolerance: settings.tolerance,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eval(j: f64, dj: Vec<f64>, g: Vec<(f64, Vec<f64>)>) -> Evaluation {
        Evaluation {
            objective: j,
            constraint_names: (0..g.len()).map(|k| format!("g{k}")).collect(),
            constraints: g.iter().map(|(v, _)| *v).collect(),
            constraint_gradients: g.into_iter().map(|(_, d)| d).collect(),
            objective_gradient: dj,
        }
    }

    /// min x² + y² s.t. 1 − x − y ≤ 0 at (½, ½): ∇J = (1, 1) = λ·(1, 1) with λ = 1 (closed form).
    #[test]
    fn an_optimum_on_a_constraint_has_its_multiplier() {
        let space = DesignSpace::unbounded(2);
        let e = eval(0.5, vec![1.0, 1.0], vec![(0.0, vec![-1.0, -1.0])]);
        let r = check(&e, &[0.5, 0.5], &space, 1.0, &KktSettings::default());
        assert!(r.residual < 1e-12 && r.satisfied, "{r:?}");
        assert!((r.multipliers["g0"] - 1.0).abs() < 1e-12);
    }

    /// The same point with the constraint 0.01 inside: not active, so the gradient is left over
    /// (the premature stop the check exists to catch). Within the active band (g = −5e-4) the
    /// multiplier balances the gradient, but complementary slackness fails.
    #[test]
    fn slack_constraints_do_not_make_a_point_stationary() {
        let space = DesignSpace::unbounded(2);
        let e = eval(0.5, vec![1.0, 1.0], vec![(-0.01, vec![-1.0, -1.0])]);
        let r = check(&e, &[0.5, 0.5], &space, 1.0, &KktSettings::default());
        assert!(!r.satisfied && (r.residual - 1.0).abs() < 1e-12, "{r:?}");
        let e = eval(0.5, vec![1.0, 1.0], vec![(-5e-4, vec![-1.0, -1.0])]);
        let r = check(&e, &[0.5, 0.5], &space, 1.0, &KktSettings::default());
        assert!(
            r.residual < 1e-12 && (r.complementarity - 5e-4).abs() < 1e-12,
            "{r:?}"
        );
        assert!(!r.satisfied, "{r:?}");
        // A multiplier of the wrong sign is no help either: g increasing along −∇J.
        let e = eval(0.5, vec![1.0, 1.0], vec![(0.0, vec![1.0, 1.0])]);
        let r = check(&e, &[0.5, 0.5], &space, 1.0, &KktSettings::default());
        assert!(!r.satisfied, "{r:?}");
    }

    /// A bound blocks the gradient: min x on [1, 2] at x = 1 has ν = 1.
    #[test]
    fn bounds_take_their_multipliers() {
        let space = DesignSpace::new(vec!["x".into()], vec![1.0], vec![2.0]).unwrap();
        let e = eval(1.0, vec![1.0], vec![]);
        let r = check(&e, &[1.0], &space, 1.0, &KktSettings::default());
        assert!(r.satisfied, "{r:?}");
        assert!((r.bound_multipliers["x:lower"] - 1.0).abs() < 1e-12);
        let r = check(&e, &[2.0], &space, 1.0, &KktSettings::default());
        assert!(!r.satisfied, "{r:?}");
    }
}
