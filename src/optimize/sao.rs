//! Sequential approximate optimization with move limits (PHYSICS.md §10.3; [LC89], [GC95]).
//!
//! Cycle i = 1, 2, … at the accepted design D_{i−1} with its true evaluation (J, g, ∇J, ∇g):
//!
//! 1. linear Taylor models J̃ = J + ∇Jᵀ ΔD, g̃_j = g_j + ∇g_jᵀ ΔD ([`LinearModel`]);
//! 2. move limits Δ_i = 15°·0.9^(i−1) intersected with the side constraints
//!    ([`super::move_limits`]);
//! 3. the MFD ([`super::mfd`]) solves the approximate problem inside that box;
//! 4. the true analysis at the new point is accepted if (D_{i−1} infeasible, max g > 0.005)
//!    the maximum violation decreased, or (D_{i−1} feasible) J decreased with max g ≤ 0.005;
//!    otherwise Δ_i is halved and 3–4 repeated, at most 4 times, for this cycle only; if no
//!    point is accepted, D_{i−1} is kept and the run stops;
//! 5. stop when |ΔJ|/|J| < 0.5 % for 2 consecutive cycles with every g ≤ 0.005, or after 15
//!    cycles.
//!
//! The observer receives one [`IterationRecord`] per cycle (iteration 0 = the start) and the
//! [`OptimizerState`] that [`resume`] continues from; a cancel flag is checked before every
//! cycle.

use super::kkt::{self, KktSettings};
use super::mfd::{minimize, MfdSettings};
use super::move_limits::{move_limit, move_limit_box};
use super::observer::{Observer, OptimizerState};
use super::problem::{Counted, DesignSpace, Evaluation, Problem, ProblemError};
use super::record::{ApproximateSolve, IterationRecord, Limits, RecordStatus};
use super::termination::Termination;
use super::OptimizeError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// SAO settings; defaults are the paper's and PHYSICS.md §10.3's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SaoSettings {
    /// i_max, cycle limit [15].
    pub max_cycles: usize,
    /// Δ₁ in design-variable units (degrees for ply angles) [15].
    pub initial_move_limit: f64,
    /// Ratio of consecutive move limits [0.9].
    pub move_limit_factor: f64,
    /// A design is feasible when every true g_j ≤ this [0.005].
    pub feasibility_tolerance: f64,
    /// Stop when |ΔJ|/|J| is below this … [0.005]
    pub relative_change: f64,
    /// … for this many consecutive cycles [2].
    pub consecutive_cycles: usize,
    /// Halvings of Δ_i tried before giving up on a cycle [4].
    pub max_halvings: usize,
    /// MFD settings for the approximate problem (tighter than CONMIN's defaults: the linear
    /// models are cheap, §10.4 "Practical advice").
    pub mfd: MfdSettings,
}

impl Default for SaoSettings {
    fn default() -> Self {
        Self {
            max_cycles: 15,
            initial_move_limit: 15.0,
            move_limit_factor: 0.9,
            feasibility_tolerance: 0.005,
            relative_change: 0.005,
            consecutive_cycles: 2,
            max_halvings: 4,
            mfd: MfdSettings {
                itmax: 100,
                delfun: 1e-6,
                dabfun: Some(1e-12),
                ctlmin: 1e-4,
                ..MfdSettings::default()
            },
        }
    }
}

impl SaoSettings {
    pub fn validate(&self) -> Result<(), OptimizeError> {
        let bad = |field: &'static str, message: &str| {
            Err(OptimizeError::InvalidSettings {
                field,
                message: message.into(),
            })
        };
        if self.max_cycles == 0 {
            return bad("max_cycles", "must be at least 1");
        }
        if !(self.initial_move_limit.is_finite() && self.initial_move_limit > 0.0) {
            return bad("initial_move_limit", "must be positive and finite");
        }
        if !(self.move_limit_factor > 0.0 && self.move_limit_factor <= 1.0) {
            return bad("move_limit_factor", "must be in (0, 1]");
        }
        if !(self.feasibility_tolerance.is_finite() && self.feasibility_tolerance >= 0.0) {
            return bad("feasibility_tolerance", "must be non-negative and finite");
        }
        if !(self.relative_change.is_finite() && self.relative_change > 0.0) {
            return bad("relative_change", "must be positive and finite");
        }
        if self.consecutive_cycles == 0 {
            return bad("consecutive_cycles", "must be at least 1");
        }
        self.mfd.validate()
    }
}

/// Caller-supplied hooks: the observer, a cancel flag and an elapsed-seconds clock.
pub struct RunOptions<'a> {
    pub observer: &'a mut dyn Observer,
    pub cancel: Option<Arc<AtomicBool>>,
    /// Elapsed seconds since the caller's start; keeps the core clock-free.
    pub clock: Option<fn() -> f64>,
}

impl<'a> RunOptions<'a> {
    pub fn new(observer: &'a mut dyn Observer) -> Self {
        Self {
            observer,
            cancel: None,
            clock: None,
        }
    }
}

/// Result of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SaoResult {
    /// Final design by name.
    pub design: BTreeMap<String, f64>,
    pub x: Vec<f64>,
    pub evaluation: Evaluation,
    pub termination: Termination,
    /// Records produced by this call (a resumed run holds only the new ones).
    pub records: Vec<IterationRecord>,
    /// State to resume from (its `finished` is set unless cancelled).
    pub state: OptimizerState,
    /// Why the run stopped, for a person.
    pub message: String,
}

/// The approximate problem of a cycle: linear Taylor models about (x₀, E₀).
#[derive(Debug, Clone)]
pub struct LinearModel<'a> {
    pub x0: &'a [f64],
    pub e0: &'a Evaluation,
}

impl LinearModel<'_> {
    fn lin(&self, v0: f64, grad: &[f64], x: &[f64]) -> f64 {
        v0 + grad
            .iter()
            .zip(x.iter().zip(self.x0))
            .map(|(g, (a, b))| g * (a - b))
            .sum::<f64>()
    }
}

impl Problem for LinearModel<'_> {
    fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation, ProblemError> {
        let e = self.e0;
        Ok(Evaluation {
            objective: self.lin(e.objective, &e.objective_gradient, x),
            constraints: e
                .constraints
                .iter()
                .zip(&e.constraint_gradients)
                .map(|(g, dg)| self.lin(*g, dg, x))
                .collect(),
            objective_gradient: e.objective_gradient.clone(),
            constraint_gradients: e.constraint_gradients.clone(),
            constraint_names: e.constraint_names.clone(),
        })
    }
    fn is_linear(&self, _j: usize) -> bool {
        true
    }
}

/// Start a run at x0 (moved into the side constraints): evaluates x0, reports iteration 0,
/// then runs the cycles.
pub fn run<P: Problem>(
    problem: P,
    space: &DesignSpace,
    x0: &[f64],
    settings: &SaoSettings,
    options: RunOptions<'_>,
) -> Result<SaoResult, OptimizeError> {
    settings.validate()?;
    let x = space.start(x0)?;
    let mut prob = Counted::new(problem);
    let e = prob.eval_checked(&x)?;
    let state = OptimizerState {
        settings: settings.clone(),
        space: space.clone(),
        cycle: 0,
        x,
        evaluation: e,
        small_changes: 0,
        evaluations: prob.evaluations,
        finished: None,
        message: None,
    };
    let record = make_record(
        &state,
        None,
        &[],
        0,
        false,
        None,
        RecordStatus::Running,
        options.clock,
    );
    let mut records = vec![record];
    if let Err(stop) = options.observer.on_iteration(&records[0], &state) {
        return Ok(finish(
            state,
            records,
            Termination::Cancelled,
            stop.to_string(),
        ));
    }
    let mut result = cycles(prob.inner, state, options)?;
    records.append(&mut result.records);
    result.records = records;
    Ok(result)
}

/// Continue from a state saved by an observer. Produces the same subsequent records as the
/// uninterrupted run (the problem must be deterministic).
pub fn resume<P: Problem>(
    problem: P,
    state: OptimizerState,
    options: RunOptions<'_>,
) -> Result<SaoResult, OptimizeError> {
    state.settings.validate()?;
    state.space.check()?;
    let n = state.space.len();
    if state.x.len() != n {
        return Err(OptimizeError::InvalidState(format!(
            "design has {} variables, design space {n}",
            state.x.len()
        )));
    }
    state.evaluation.validate(n)?;
    if let Some(t) = state.finished {
        let message = state
            .message
            .clone()
            .unwrap_or_else(|| "already finished".into());
        return Ok(finish(state, vec![], t, message));
    }
    cycles(problem, state, options)
}

fn max_g(e: &Evaluation) -> f64 {
    e.max_constraint()
}

fn cycles<P: Problem>(
    problem: P,
    mut state: OptimizerState,
    options: RunOptions<'_>,
) -> Result<SaoResult, OptimizeError> {
    let st = state.settings.clone();
    let mut prob = Counted::new(problem);
    prob.evaluations = state.evaluations;
    let mut records = Vec::new();
    let tol = st.feasibility_tolerance;
    loop {
        if let Some(c) = &options.cancel {
            if c.load(Ordering::SeqCst) {
                return Ok(finish(
                    state,
                    records,
                    Termination::Cancelled,
                    "cancel flag raised".into(),
                ));
            }
        }
        let i = state.cycle + 1;
        let x = state.x.clone();
        let e = state.evaluation.clone();
        let feasible = max_g(&e) <= tol;
        let mut delta = move_limit(i, st.initial_move_limit, st.move_limit_factor);
        let mut accepted: Option<(Vec<f64>, Evaluation)> = None;
        let mut halvings = 0;
        let mut last_box;
        let mut last_solve;
        let mut stationary = false;
        loop {
            let bx = move_limit_box(&state.space, &x, delta);
            let model = LinearModel { x0: &x, e0: &e };
            let sol = minimize(model, &bx, &x, &st.mfd)?;
            last_solve = Some(ApproximateSolve {
                iterations: sol.info.iterations.len(),
                termination: sol.termination,
                predicted_objective: sol.evaluation.objective,
                predicted_max_constraint: max_g(&sol.evaluation),
            });
            last_box = Some((bx, delta));
            let step_max = sol
                .x
                .iter()
                .zip(&x)
                .map(|(a, b)| (a - b).abs() / b.abs().max(1.0))
                .fold(0.0, f64::max);
            if step_max <= 1e-12 {
                // The current design is a Kuhn–Tucker point of the approximate problem (or no
                // direction reduces its violation): nothing to try.
                stationary = true;
                break;
            }
            let en = prob.eval_checked(&sol.x)?;
            let ok = if !feasible {
                max_g(&en) < max_g(&e)
            } else {
                en.objective < e.objective && max_g(&en) <= tol
            };
            if ok {
                accepted = Some((sol.x, en));
                break;
            }
            if halvings >= st.max_halvings {
                break;
            }
            halvings += 1;
            delta *= 0.5;
        }
        state.cycle = i;
        state.evaluations = prob.evaluations;
        let (term, message): (Option<Termination>, String);
        let step: Vec<f64>;
        let was_accepted = accepted.is_some();
        match accepted {
            Some((xn, en)) => {
                let rel = (en.objective - e.objective).abs() / e.objective.abs().max(1e-300);
                step = xn.iter().zip(&x).map(|(a, b)| a - b).collect();
                state.small_changes = if rel < st.relative_change {
                    state.small_changes + 1
                } else {
                    0
                };
                state.x = xn;
                state.evaluation = en;
                let feas_now = max_g(&state.evaluation) <= tol;
                if feas_now && state.small_changes >= st.consecutive_cycles {
                    term = Some(Termination::Converged);
                    message = format!(
                        "|ΔJ|/|J| < {} for {} consecutive cycles",
                        st.relative_change, st.consecutive_cycles
                    );
                } else if i >= st.max_cycles {
                    term = Some(if feas_now {
                        Termination::IterationLimit
                    } else {
                        Termination::Infeasible
                    });
                    message = format!("cycle limit {} reached", st.max_cycles);
                } else {
                    term = None;
                    message = String::new();
                }
            }
            None => {
                step = vec![0.0; x.len()];
                term = Some(if feasible {
                    Termination::Converged
                } else {
                    Termination::Infeasible
                });
                message = if stationary {
                    "the current design solves the approximate problem (Kuhn–Tucker point of the linear models)".into()
                } else {
                    format!(
                        "no acceptable point after {} halvings of the move limit; kept the current design",
                        st.max_halvings
                    )
                };
            }
        }
        // "Converged" by the paper's rules is checked against the Kuhn–Tucker conditions of the
        // true problem: a stop where they fail is reported as `stalled`.
        let mut message = message;
        let mut term = term;
        let mut report = None;
        if term.is_some() {
            let r = kkt::check(
                &state.evaluation,
                &state.x,
                &state.space,
                state.evaluation.objective,
                &KktSettings {
                    feasibility_tolerance: tol,
                    ..KktSettings::default()
                },
            );
            if term == Some(Termination::Converged) && !r.satisfied {
                term = Some(Termination::Stalled);
                message = format!(
                    "{message}; but the Kuhn–Tucker conditions of the true problem do not hold (residual {:.2e} per unit, complementarity {:.2e}, tolerance {:.0e})",
                    r.relative_residual, r.complementarity, r.tolerance
                );
            }
            report = Some(r);
        }
        if let Some(t) = term {
            state.finished = Some(t);
            state.message = Some(message.clone());
        }
        let status = term.map_or(RecordStatus::Running, RecordStatus::from);
        let mut record = make_record(
            &state,
            last_box.as_ref().map(|(b, d)| (b, *d)),
            &step,
            halvings,
            was_accepted,
            last_solve,
            status,
            options.clock,
        );
        record.kkt = report;
        let observed = options.observer.on_iteration(&record, &state);
        records.push(record);
        if let Err(stop) = observed {
            if term.is_none() {
                return Ok(finish(
                    state,
                    records,
                    Termination::Cancelled,
                    stop.to_string(),
                ));
            }
        }
        if let Some(t) = term {
            return Ok(finish(state, records, t, message));
        }
    }
}

fn finish(
    state: OptimizerState,
    records: Vec<IterationRecord>,
    termination: Termination,
    message: String,
) -> SaoResult {
    SaoResult {
        design: named(&state.space.names, &state.x),
        x: state.x.clone(),
        evaluation: state.evaluation.clone(),
        termination,
        records,
        state,
        message,
    }
}

fn named(names: &[String], v: &[f64]) -> BTreeMap<String, f64> {
    names.iter().cloned().zip(v.iter().copied()).collect()
}

#[allow(clippy::too_many_arguments)]
fn make_record(
    state: &OptimizerState,
    bx: Option<(&DesignSpace, f64)>,
    step: &[f64],
    halvings: usize,
    accepted: bool,
    approximate: Option<ApproximateSolve>,
    status: RecordStatus,
    clock: Option<fn() -> f64>,
) -> IterationRecord {
    let names = &state.space.names;
    let e = &state.evaluation;
    let ct = state.settings.mfd.ct;
    let mut move_limits = BTreeMap::new();
    let mut active_bounds = Vec::new();
    if let Some((b, _)) = bx {
        for (i, name) in names.iter().enumerate() {
            move_limits.insert(
                name.clone(),
                Limits {
                    lower: b.lower[i],
                    upper: b.upper[i],
                },
            );
            let x = state.x[i];
            if (x - b.lower[i]).abs() <= 1e-9 * b.lower[i].abs().max(1.0) {
                active_bounds.push(format!("{name}:lower"));
            } else if (x - b.upper[i]).abs() <= 1e-9 * b.upper[i].abs().max(1.0) {
                active_bounds.push(format!("{name}:upper"));
            }
        }
    }
    let step_v: Vec<f64> = if step.is_empty() {
        vec![0.0; names.len()]
    } else {
        step.to_vec()
    };
    IterationRecord {
        iteration: state.cycle,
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
        move_limit: bx.map(|(_, d)| d),
        move_limits,
        active_set: e
            .constraint_names
            .iter()
            .zip(&e.constraints)
            .filter(|(_, g)| **g >= ct)
            .map(|(n, _)| n.clone())
            .collect(),
        active_bounds,
        step_norm: step_v.iter().fold(0.0, |a, v| a.max(v.abs())),
        step: named(names, &step_v),
        accepted,
        halvings,
        approximate,
        evaluations: state.evaluations,
        wall_time_s: clock.map(|c| c()),
        status,
        kkt: None,
        start: None,
        evaluation_error: None,
    }
}
