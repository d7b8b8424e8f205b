//! Trust-region sequential quadratic programming, Fletcher's Sℓ1QP (Nocedal & Wright,
//! Numerical Optimization, 2nd ed., §18.5; PHYSICS.md §10.5), for
//!
//! ```text
//!     minimize J(x)   subject to   g_j(x) ≤ 0,   x_L ≤ x ≤ x_U
//! ```
//!
//! At the iterate x_k, with the objective scaled by its value at the start (f = J/|J₀|, so
//! that tolerances mean the same for every problem) and B_k a quasi-Newton model of the
//! Hessian of the Lagrangian, the step d solves the elastic QP
//!
//! ```text
//!     min  ∇fᵀd + ½ dᵀ B d + μ Σ t_j
//!     s.t. g_j + ∇g_jᵀ d ≤ t_j,  t_j ≥ 0,   |d_i| ≤ Δ,   x_L ≤ x + d ≤ x_U
//! ```
//!
//! (always feasible; Clarabel solves it, [`super::qp`]). The trust radius Δ plays the paper's
//! move limits. The trial point is accepted when the ℓ1 merit φ = f + μ Σ max(0, g_j) falls by
//! at least η = 0.1 of the model's prediction; Δ shrinks to ¼‖d‖∞ on rejection and doubles
//! after a good step that reached the boundary. B is updated by damped BFGS (Powell) with the
//! QP's multipliers, started from a scaled identity and rescaled once (Shanno–Phua). The run
//! stops when the true problem satisfies its Kuhn–Tucker conditions ([`super::kkt`]), when Δ
//! falls below its minimum (`stalled` unless the conditions hold), or at the iteration limit.
//!
//! Each iteration is one true evaluation and one [`IterationRecord`]; the [`SqpState`] saved
//! with it resumes the run exactly.

use super::kkt::{self, KktSettings};
use super::observer::Observer;
use super::problem::{Counted, DesignSpace, Evaluation, Problem};
use super::qp;
use super::record::{ApproximateSolve, IterationRecord, Limits, RecordStatus};
use super::termination::Termination;
use super::OptimizeError;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Settings of the SQP method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SqpSettings {
    /// True evaluations at most (the start included in the count of records, not here) [60].
    pub max_iterations: usize,
    /// Δ₀, design units (the paper's first move limit, 15°) [15].
    pub initial_trust_radius: f64,
    /// Δ never grows beyond this [45].
    pub max_trust_radius: f64,
    /// Stop when Δ falls below this [1e-6].
    pub min_trust_radius: f64,
    /// Acceptance threshold on actual/predicted merit reduction [0.1].
    pub eta: f64,
    /// Initial ℓ1 penalty on constraint violation, in units of f = J/|J₀| [10].
    pub initial_penalty: f64,
    /// Convergence test of the true problem.
    pub kkt: KktSettings,
}

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            max_iterations: 60,
            initial_trust_radius: 15.0,
            max_trust_radius: 45.0,
            min_trust_radius: 1e-6,
            eta: 0.1,
            initial_penalty: 10.0,
            kkt: KktSettings {
                feasibility_tolerance: 1e-6,
                ..KktSettings::default()
            },
        }
    }
}

impl SqpSettings {
    pub fn validate(&self) -> Result<(), OptimizeError> {
        let bad = |field: &'static str, message: &str| {
            Err(OptimizeError::InvalidSettings {
                field,
                message: message.into(),
            })
        };
        if self.max_iterations == 0 {
            return bad("max_iterations", "must be at least 1");
        }
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !(positive(self.initial_trust_radius)
            && positive(self.max_trust_radius)
            && positive(self.min_trust_radius))
            || self.min_trust_radius > self.initial_trust_radius
            || self.initial_trust_radius > self.max_trust_radius
        {
            return bad(
                "trust_radius",
                "needs 0 < min_trust_radius ≤ initial_trust_radius ≤ max_trust_radius",
            );
        }
        if !(self.eta > 0.0 && self.eta < 1.0) {
            return bad("eta", "must be in (0, 1)");
        }
        if !positive(self.initial_penalty) {
            return bad("initial_penalty", "must be positive");
        }
        let k = &self.kkt;
        if !(k.tolerance > 0.0 && k.active_tolerance >= 0.0 && k.feasibility_tolerance >= 0.0) {
            return bad(
                "kkt",
                "tolerances must be non-negative (the KKT tolerance positive)",
            );
        }
        Ok(())
    }
}

/// Everything needed to continue after a saved iteration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SqpState {
    pub settings: SqpSettings,
    pub space: DesignSpace,
    /// Iterations completed (0 = only the start evaluated).
    pub iteration: usize,
    pub x: Vec<f64>,
    pub evaluation: Evaluation,
    /// |J₀|: the objective scale.
    pub scale: f64,
    /// B, row-major n × n, in units of f = J/|J₀| per design unit².
    pub hessian: Vec<f64>,
    /// Whether B has had its Shanno–Phua rescaling.
    pub hessian_scaled: bool,
    pub trust_radius: f64,
    pub penalty: f64,
    /// Multipliers of the last QP (per constraint, units of f).
    pub multipliers: Vec<f64>,
    pub evaluations: u64,
    pub finished: Option<Termination>,
    /// Why it ended (with `finished`).
    #[serde(default)]
    pub message: Option<String>,
}

/// Result of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct SqpResult {
    pub design: BTreeMap<String, f64>,
    pub x: Vec<f64>,
    pub evaluation: Evaluation,
    pub termination: Termination,
    /// Records produced by this call (a resumed run holds only the new ones).
    pub records: Vec<IterationRecord>,
    pub state: SqpState,
    pub kkt: kkt::KktReport,
    pub message: String,
}

/// Caller hooks: the observer and an elapsed-seconds clock. Cancellation goes through the
/// observer (it returns [`ObserverStop`]) or the problem (its evaluation fails).
pub struct SqpOptions<'a> {
    pub observer: &'a mut dyn Observer<SqpState>,
    pub clock: Option<&'a dyn Fn() -> f64>,
}

fn violation(e: &Evaluation) -> f64 {
    e.constraints.iter().map(|g| g.max(0.0)).sum()
}

fn merit(e: &Evaluation, scale: f64, penalty: f64) -> f64 {
    e.objective / scale + penalty * violation(e)
}

/// Start a run at x0 (moved into the bounds): evaluates it, reports iteration 0, iterates.
pub fn run<P: Problem>(
    problem: P,
    space: &DesignSpace,
    x0: &[f64],
    settings: &SqpSettings,
    options: SqpOptions<'_>,
) -> Result<SqpResult, OptimizeError> {
    settings.validate()?;
    let x = space.start(x0)?;
    let mut prob = Counted::new(problem);
    let e = prob.eval_checked(&x)?;
    let n = x.len();
    let scale = e.objective.abs().max(1e-300);
    let g_scaled = e
        .objective_gradient
        .iter()
        .fold(0.0f64, |a, v| a.max(v.abs()))
        / scale;
    // B₀ = β I with β such that the first Newton step is about one trust radius long.
    let beta = (g_scaled / settings.initial_trust_radius).max(1e-12);
    let mut hessian = vec![0.0; n * n];
    for i in 0..n {
        hessian[i * n + i] = beta;
    }
    let m = e.constraints.len();
    let state = SqpState {
        settings: settings.clone(),
        space: space.clone(),
        iteration: 0,
        x,
        evaluation: e,
        scale,
        hessian,
        hessian_scaled: false,
        trust_radius: settings.initial_trust_radius,
        penalty: settings.initial_penalty,
        multipliers: vec![0.0; m],
        evaluations: prob.evaluations,
        finished: None,
        message: None,
    };
    let report = kkt_report(&state);
    let status = if report.satisfied {
        RecordStatus::Converged
    } else {
        RecordStatus::Running
    };
    let record = make_record(
        &state,
        None,
        &[],
        true,
        None,
        Some(report.clone()),
        status,
        &options,
    );
    let mut records = vec![record];
    if report.satisfied {
        let mut state = state;
        state.finished = Some(Termination::Converged);
        state.message = Some("the start satisfies the Kuhn–Tucker conditions".into());
        let _ = options.observer.on_iteration(&records[0], &state);
        return Ok(finish(
            state,
            records,
            Termination::Converged,
            report,
            "the start satisfies the Kuhn–Tucker conditions".into(),
        ));
    }
    if let Err(stop) = options.observer.on_iteration(&records[0], &state) {
        return Ok(finish(
            state,
            records,
            Termination::Cancelled,
            report,
            stop.to_string(),
        ));
    }
    let mut result = iterate(prob.inner, state, options)?;
    records.append(&mut result.records);
    result.records = records;
    Ok(result)
}

/// Continue from a saved state (the problem must be deterministic).
pub fn resume<P: Problem>(
    problem: P,
    state: SqpState,
    options: SqpOptions<'_>,
) -> Result<SqpResult, OptimizeError> {
    state.settings.validate()?;
    state.space.check()?;
    let n = state.space.len();
    if state.x.len() != n || state.hessian.len() != n * n {
        return Err(OptimizeError::InvalidState(format!(
            "design of {} variables and a Hessian of {} entries for a space of {n}",
            state.x.len(),
            state.hessian.len()
        )));
    }
    state.evaluation.validate(n)?;
    if state.multipliers.len() != state.evaluation.constraints.len() {
        return Err(OptimizeError::InvalidState(
            "multipliers and constraints differ in number".into(),
        ));
    }
    if let Some(t) = state.finished {
        let report = kkt_report(&state);
        let message = state
            .message
            .clone()
            .unwrap_or_else(|| "already finished".into());
        return Ok(finish(state, vec![], t, report, message));
    }
    iterate(problem, state, options)
}

fn kkt_report(state: &SqpState) -> kkt::KktReport {
    kkt::check(
        &state.evaluation,
        &state.x,
        &state.space,
        state.scale,
        &state.settings.kkt,
    )
}

/// The elastic QP at the state: its step, slack, multipliers and predicted merit reduction.
struct QpStep {
    d: Vec<f64>,
    multipliers: Vec<f64>,
    predicted: f64,
    /// The model's J and max g at x + d.
    predicted_objective: f64,
    predicted_max_constraint: f64,
    /// Rows of the trust region box that bind, as `name:lower|upper`.
    box_lower: Vec<f64>,
    box_upper: Vec<f64>,
}

/// The QP at the state. With `shifted`, the constraint values are replaced by the given ones
/// (the second-order correction: ĝ = g(x + d) − ∇g(x)ᵀd).
fn solve_subproblem(
    state: &SqpState,
    penalty: f64,
    shifted: Option<&[f64]>,
) -> Result<QpStep, String> {
    let e = &state.evaluation;
    let g0: &[f64] = shifted.unwrap_or(&e.constraints);
    let (n, m) = (state.x.len(), e.constraints.len());
    let nz = n + m;
    let b = DMatrix::from_row_slice(n, n, &state.hessian);
    let mut h = DMatrix::zeros(nz, nz);
    h.view_mut((0, 0), (n, n)).copy_from(&b);
    let mut c = DVector::zeros(nz);
    for i in 0..n {
        c[i] = e.objective_gradient[i] / state.scale;
    }
    for j in 0..m {
        c[n + j] = penalty;
    }
    let rows = 2 * m + 2 * n;
    let mut a = DMatrix::zeros(rows, nz);
    let mut rhs = DVector::zeros(rows);
    for j in 0..m {
        for i in 0..n {
            a[(j, i)] = e.constraint_gradients[j][i];
        }
        a[(j, n + j)] = -1.0;
        rhs[j] = -g0[j];
        a[(m + j, n + j)] = -1.0;
    }
    let delta = state.trust_radius;
    let mut box_lower = vec![0.0; n];
    let mut box_upper = vec![0.0; n];
    for i in 0..n {
        let up = delta.min(state.space.upper[i] - state.x[i]).max(0.0);
        let lo = delta.min(state.x[i] - state.space.lower[i]).max(0.0);
        box_upper[i] = state.x[i] + up;
        box_lower[i] = state.x[i] - lo;
        a[(2 * m + i, i)] = 1.0;
        rhs[2 * m + i] = up;
        a[(2 * m + n + i, i)] = -1.0;
        rhs[2 * m + n + i] = lo;
    }
    let sol =
        qp::solve(&h, &c, &a, &rhs).map_err(|err| format!("the QP subproblem failed: {err}"))?;
    let d: Vec<f64> = (0..n)
        .map(|i| sol.z[i].clamp(box_lower[i] - state.x[i], box_upper[i] - state.x[i]))
        .collect();
    let dv = DVector::from_column_slice(&d);
    let lin_g: Vec<f64> = (0..m)
        .map(|j| {
            g0[j]
                + e.constraint_gradients[j]
                    .iter()
                    .zip(&d)
                    .map(|(g, s)| g * s)
                    .sum::<f64>()
        })
        .collect();
    let grad_f: f64 = (0..n).map(|i| c[i] * d[i]).sum();
    let quad = 0.5 * dv.dot(&(&b * &dv));
    let model_violation: f64 = lin_g.iter().map(|g| g.max(0.0)).sum();
    let predicted = penalty * violation(e) - (grad_f + quad + penalty * model_violation);
    Ok(QpStep {
        predicted_objective: e.objective + state.scale * grad_f,
        predicted_max_constraint: lin_g.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        multipliers: (0..m).map(|j| sol.multipliers[j]).collect(),
        d,
        predicted,
        box_lower,
        box_upper,
    })
}

/// B ← β I with β such that a steepest-descent step spans the trust radius.
fn reset_hessian(state: &mut SqpState) {
    let n = state.x.len();
    let g = state
        .evaluation
        .objective_gradient
        .iter()
        .fold(0.0f64, |a, v| a.max(v.abs()))
        / state.scale;
    let beta = (g / state.trust_radius.max(1e-12)).max(1e-12);
    state.hessian = vec![0.0; n * n];
    for i in 0..n {
        state.hessian[i * n + i] = beta;
    }
    state.hessian_scaled = false;
}

fn lagrangian_gradient(e: &Evaluation, scale: f64, lambda: &[f64]) -> DVector<f64> {
    let n = e.objective_gradient.len();
    let mut g = DVector::from_iterator(n, e.objective_gradient.iter().map(|v| v / scale));
    for (j, l) in lambda.iter().enumerate() {
        for i in 0..n {
            g[i] += l * e.constraint_gradients[j][i];
        }
    }
    g
}

/// Damped BFGS (Powell; Nocedal & Wright Procedure 18.2) of B with step s and gradient change y.
fn bfgs_update(state: &mut SqpState, s: &DVector<f64>, y: &DVector<f64>) {
    let n = s.len();
    let mut b = DMatrix::from_row_slice(n, n, &state.hessian);
    let sy = s.dot(y);
    if !state.hessian_scaled && sy > 0.0 {
        // Shanno–Phua: scale B₀ by yᵀy / sᵀy before the first update.
        b = DMatrix::identity(n, n) * (y.dot(y) / sy);
        state.hessian_scaled = true;
    }
    let bs = &b * s;
    let sbs = s.dot(&bs);
    if !(sbs > 0.0 && sbs.is_finite()) {
        return;
    }
    let theta = if sy >= 0.2 * sbs {
        1.0
    } else {
        0.8 * sbs / (sbs - sy)
    };
    let r = y * theta + &bs * (1.0 - theta);
    let sr = s.dot(&r);
    if !(sr > 0.0 && sr.is_finite()) {
        return;
    }
    let nb = &b - (&bs * bs.transpose()) / sbs + (&r * r.transpose()) / sr;
    if nb.iter().all(|v| v.is_finite()) {
        // Keep B symmetric to the last bit.
        let sym = (&nb + nb.transpose()) * 0.5;
        state.hessian = sym.transpose().iter().copied().collect();
    }
}

fn iterate<P: Problem>(
    problem: P,
    mut state: SqpState,
    options: SqpOptions<'_>,
) -> Result<SqpResult, OptimizeError> {
    let st = state.settings.clone();
    let mut prob = Counted::new(problem);
    prob.evaluations = state.evaluations;
    let mut records = Vec::new();
    loop {
        let i = state.iteration + 1;
        let mut failure: Option<String> = None;
        // The ℓ1 penalty must exceed the multipliers for the merit function to be exact.
        let lmax = state.multipliers.iter().copied().fold(0.0, f64::max);
        if state.penalty < 1.5 * lmax {
            state.penalty = 2.0 * lmax;
        }
        // A subproblem the QP solver cannot solve (a Hessian gone bad in rounding) is retried
        // once from a fresh scaled-identity Hessian; if that fails too the run ends here.
        let first = match solve_subproblem(&state, state.penalty, None) {
            Ok(step) => Ok(step),
            Err(_) => {
                reset_hessian(&mut state);
                solve_subproblem(&state, state.penalty, None)
            }
        };
        let mut step = match first {
            Ok(step) => step,
            Err(why) => {
                let report = kkt_report(&state);
                let t = if report.satisfied {
                    Termination::Converged
                } else {
                    stalled_or_infeasible(&report)
                };
                state.iteration = i;
                state.finished = Some(t);
                state.message = Some(why.clone());
                let record = make_record(
                    &state,
                    None,
                    &[],
                    false,
                    None,
                    Some(report.clone()),
                    t.into(),
                    &options,
                );
                let _ = options.observer.on_iteration(&record, &state);
                records.push(record);
                return Ok(finish(state, records, t, report, why));
            }
        };
        // Linearized constraints that the trust region cannot satisfy at this penalty: raise
        // it (up to 1e8) while that buys a smaller linearized violation.
        for _ in 0..3 {
            if step.predicted_max_constraint <= st.kkt.feasibility_tolerance || state.penalty >= 1e8
            {
                break;
            }
            let Ok(trial) = solve_subproblem(&state, state.penalty * 10.0, None) else {
                break;
            };
            if trial.predicted_max_constraint < step.predicted_max_constraint - 1e-12 {
                state.penalty *= 10.0;
                step = trial;
            } else {
                break;
            }
        }
        let d_norm = step.d.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let phi0 = merit(&state.evaluation, state.scale, state.penalty);
        if d_norm <= st.min_trust_radius * 1e-3 || step.predicted <= 1e-15 * phi0.abs().max(1.0) {
            // The model offers nothing: the current design solves the subproblem.
            let report = kkt_report(&state);
            let (t, msg) = if report.satisfied {
                (
                    Termination::Converged,
                    "the Kuhn–Tucker conditions hold at the design".to_string(),
                )
            } else {
                (
                    stalled_or_infeasible(&report),
                    format!(
                        "the quadratic model predicts no decrease, but the Kuhn–Tucker conditions do not hold: residual {:.2e} per unit, complementarity {:.2e} (tolerance {:.0e}), max g = {:.2e}",
                        report.relative_residual, report.complementarity, report.tolerance, report.max_constraint
                    ),
                )
            };
            state.iteration = i;
            state.finished = Some(t);
            state.message = Some(msg.clone());
            let record = make_record(
                &state,
                Some(&step),
                &vec![0.0; step.d.len()],
                false,
                None,
                Some(report.clone()),
                t.into(),
                &options,
            );
            let _ = options.observer.on_iteration(&record, &state);
            records.push(record);
            return Ok(finish(state, records, t, report, msg));
        }
        let trial_point = |d: &[f64]| {
            let mut xn: Vec<f64> = state.x.iter().zip(d).map(|(x, d)| x + d).collect();
            state.space.clamp(&mut xn);
            xn
        };
        let mut xn = trial_point(&step.d);
        // A trial point whose evaluation fails (a trim that does not converge there) is a
        // rejected step: the trust region shrinks and the iterate stays.
        let trial = match prob.eval_checked(&xn) {
            Ok(e) => Some(e),
            Err(OptimizeError::Problem(e)) => {
                failure = Some(e.to_string());
                None
            }
            Err(e) => return Err(e),
        };
        let mut en = trial.clone().unwrap_or_else(|| state.evaluation.clone());
        let mut ratio = match &trial {
            Some(e) => (phi0 - merit(e, state.scale, state.penalty)) / step.predicted,
            None => f64::NEG_INFINITY,
        };
        if trial.is_some() && ratio < st.eta && violation(&en) > 0.0 {
            // Second-order correction (Nocedal & Wright §18.5, Maratos effect): the constraint
            // curvature made the trial infeasible; re-solve with the constraints shifted to
            // their values at the trial and judge the corrected point by the original
            // prediction. One more evaluation.
            let shifted: Vec<f64> = (0..en.constraints.len())
                .map(|j| {
                    en.constraints[j]
                        - state.evaluation.constraint_gradients[j]
                            .iter()
                            .zip(&step.d)
                            .map(|(g, d)| g * d)
                            .sum::<f64>()
                })
                .collect();
            if let Ok(soc) = solve_subproblem(&state, state.penalty, Some(&shifted)) {
                let xc = trial_point(&soc.d);
                match prob.eval_checked(&xc) {
                    Ok(ec) => {
                        let rc = (phi0 - merit(&ec, state.scale, state.penalty)) / step.predicted;
                        if rc >= st.eta {
                            xn = xc;
                            en = ec;
                            ratio = rc;
                        }
                    }
                    Err(OptimizeError::Problem(e)) => failure = Some(e.to_string()),
                    Err(e) => return Err(e),
                }
            }
        }
        let accepted = ratio >= st.eta;
        let approx = ApproximateSolve {
            iterations: 0,
            termination: Termination::Converged,
            predicted_objective: step.predicted_objective,
            predicted_max_constraint: step.predicted_max_constraint,
        };
        let taken: Vec<f64>;
        if accepted {
            let s = DVector::from_iterator(xn.len(), xn.iter().zip(&state.x).map(|(a, b)| a - b));
            let y = lagrangian_gradient(&en, state.scale, &step.multipliers)
                - lagrangian_gradient(&state.evaluation, state.scale, &step.multipliers);
            bfgs_update(&mut state, &s, &y);
            taken = s.iter().copied().collect();
            state.x = xn;
            state.evaluation = en;
            state.multipliers = step.multipliers.clone();
            if ratio > 0.75 && d_norm >= 0.8 * state.trust_radius {
                state.trust_radius = (2.0 * state.trust_radius).min(st.max_trust_radius);
            }
        } else {
            taken = vec![0.0; state.x.len()];
            state.trust_radius = 0.25 * d_norm.min(state.trust_radius);
        }
        state.iteration = i;
        state.evaluations = prob.evaluations;
        let report = kkt_report(&state);
        let term = if accepted && report.satisfied {
            Some((
                Termination::Converged,
                "the Kuhn–Tucker conditions hold at the design".to_string(),
            ))
        } else if state.trust_radius < st.min_trust_radius {
            let t = if report.satisfied {
                Termination::Converged
            } else {
                stalled_or_infeasible(&report)
            };
            Some((t, format!(
                "the trust radius fell below {:.0e} with the Kuhn–Tucker residual at {:.2e} per unit, complementarity {:.2e} and max g = {:.2e}",
                st.min_trust_radius, report.relative_residual, report.complementarity, report.max_constraint
            )))
        } else if i >= st.max_iterations {
            let t = if report.feasible {
                Termination::IterationLimit
            } else {
                Termination::Infeasible
            };
            Some((t, format!("iteration limit {} reached", st.max_iterations)))
        } else {
            None
        };
        if let Some((t, msg)) = &term {
            state.finished = Some(*t);
            state.message = Some(msg.clone());
        }
        let status = term
            .as_ref()
            .map_or(RecordStatus::Running, |(t, _)| (*t).into());
        let mut record = make_record(
            &state,
            Some(&step),
            &taken,
            accepted,
            Some(approx),
            Some(report.clone()),
            status,
            &options,
        );
        record.evaluation_error = failure;
        let observed = options.observer.on_iteration(&record, &state);
        records.push(record);
        if let Some((t, msg)) = term {
            return Ok(finish(state, records, t, report, msg));
        }
        if let Err(stop) = observed {
            return Ok(finish(
                state,
                records,
                Termination::Cancelled,
                report,
                stop.to_string(),
            ));
        }
    }
}

fn stalled_or_infeasible(report: &kkt::KktReport) -> Termination {
    if report.feasible {
        Termination::Stalled
    } else {
        Termination::Infeasible
    }
}

fn finish(
    state: SqpState,
    records: Vec<IterationRecord>,
    termination: Termination,
    kkt: kkt::KktReport,
    message: String,
) -> SqpResult {
    SqpResult {
        design: named(&state.space.names, &state.x),
        x: state.x.clone(),
        evaluation: state.evaluation.clone(),
        termination,
        records,
        state,
        kkt,
        message,
    }
}

fn named(names: &[String], v: &[f64]) -> BTreeMap<String, f64> {
    names.iter().cloned().zip(v.iter().copied()).collect()
}

#[allow(clippy::too_many_arguments)]
fn make_record(
    state: &SqpState,
    step: Option<&QpStep>,
    taken: &[f64],
    accepted: bool,
    approximate: Option<ApproximateSolve>,
    kkt: Option<kkt::KktReport>,
    status: RecordStatus,
    options: &SqpOptions<'_>,
) -> IterationRecord {
    let names = &state.space.names;
    let e = &state.evaluation;
    let mut move_limits = BTreeMap::new();
    let mut active_bounds = Vec::new();
    if let Some(s) = step {
        for (i, name) in names.iter().enumerate() {
            move_limits.insert(
                name.clone(),
                Limits {
                    lower: s.box_lower[i],
                    upper: s.box_upper[i],
                },
            );
        }
    }
    for (i, name) in names.iter().enumerate() {
        let x = state.x[i];
        let (lo, up) = (state.space.lower[i], state.space.upper[i]);
        if lo.is_finite() && (x - lo).abs() <= 1e-9 * lo.abs().max(1.0) {
            active_bounds.push(format!("{name}:lower"));
        } else if up.is_finite() && (x - up).abs() <= 1e-9 * up.abs().max(1.0) {
            active_bounds.push(format!("{name}:upper"));
        }
    }
    let taken: Vec<f64> = if taken.is_empty() {
        vec![0.0; names.len()]
    } else {
        taken.to_vec()
    };
    let active_tol = state.settings.kkt.active_tolerance;
    IterationRecord {
        iteration: state.iteration,
        design: named(names, &state.x),
        objective: e.objective,
        constraints: named(&e.constraint_names, &e.constraints),
        max_constraint: e.max_constraint(),
        objective_gradient: named(names, &e.objective_gradient),
        constraint_gradients: e
            .constraint_names
            .iter()
            .cloned()
            .zip(e.constraint_gradients.iter().map(|g| named(names, g)))
            .collect(),
        move_limit: step.map(|_| state.trust_radius),
        move_limits,
        active_set: e
            .constraint_names
            .iter()
            .zip(&e.constraints)
            .filter(|(_, g)| **g >= -active_tol)
            .map(|(n, _)| n.clone())
            .collect(),
        active_bounds,
        step_norm: taken.iter().fold(0.0, |a, v| a.max(v.abs())),
        step: named(names, &taken),
        accepted,
        halvings: 0,
        approximate,
        evaluations: state.evaluations,
        wall_time_s: options.clock.map(|c| c()),
        status,
        kkt,
        start: None,
        evaluation_error: None,
    }
}
