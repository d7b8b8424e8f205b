//! The `optimization` job: the paper's design problem (PHYSICS.md §10–11) over the ply-angle
//! design variables of the spar, solved by the sequential approximate optimizer with move limits
//! ([`crate::optimize::sao`]), one stored [`IterationRecord`](crate::optimize::record::IterationRecord)
//! per cycle.
//!
//! ```text
//! minimize J(θ)   (Eq. 3)   subject to   1 − ω_k/ω_k^L ≤ 0,  ω_k/ω_k^U − 1 ≤ 0   (1L, 1F, 1T windows)
//!                                        g_s(σ_k) ≤ 0                            (stability, §10.2)
//! ```
//!
//! Every evaluation is a complete trimmed analysis (section → modes → trim with the periodic
//! response → hub loads → Floquet). Gradients are, by default, the exact sensitivities of the
//! paper's Eq. (5) ([`crate::sensitivity`]: chain rule through the section constants, the modes,
//! the implicit FET/trim derivative and the Floquet sensitivity ODE), at a fraction of one
//! analysis. `"gradients": "finite_difference"` switches to central differences of complete
//! analyses (step `fd_step_deg`, default 0.5°, with the trim converged to 1e-9 so that its
//! residual does not pollute the quotient, §9.5; 1 + 2n analyses per cycle).
//!
//! ```json
//! {"kind": "optimization", "rotor": {…}, "blade": {"spar": {…, "design_variables": {"theta1": 15}}, …},
//!  "flight": {…},
//!  "design_variables": {"theta1": {"lower": -90, "upper": 90}},
//!  "constraints": {"frequencies": {"1L": [0.6, 0.8], "1F": [1.08, 1.18], "1T": [2.5, 6.5]},
//!                  "stability": {"modes": ["1L"], "margin": {"reading": "plain", "sigma_ref": 0.01}}},
//!  "optimizer": {"max_cycles": 15, "gradients": "exact"}}
//! ```

use crate::analysis::{modal_model_cancellable, stability, trimmed_response_from, TrimStart};
use crate::job::{JobError, JobObserver};
use crate::optimize::observer::{Observer, ObserverStop, OptimizerState};
use crate::optimize::problem::{DesignSpace, Evaluation, Problem, ProblemError};
use crate::optimize::record::IterationRecord;
use crate::optimize::sao::{self, RunOptions, SaoSettings};
use crate::sensitivity::analysis_sensitivities;
use crate::spec::{from_value, ValidationErrors};
use crate::stability::{evaluate_constraint, DampingMargin};
use serde::{Deserialize, Serialize};
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;

/// Bounds of one design variable, degrees.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariableBounds {
    #[serde(default = "minus_ninety")]
    pub lower: f64,
    #[serde(default = "ninety")]
    pub upper: f64,
}
fn minus_ninety() -> f64 {
    -90.0
}
fn ninety() -> f64 {
    90.0
}

/// The stability constraint: which Floquet modes, and which reading of the margin (§11.4).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StabilitySpec {
    #[serde(default = "lag_mode")]
    pub modes: Vec<String>,
    #[serde(default)]
    pub margin: DampingMargin,
}
fn lag_mode() -> Vec<String> {
    vec!["1L".into()]
}

/// Constraint set; defaults are the paper's (§11.4, ε_k = 0).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstraintSpec {
    #[serde(default = "paper_windows")]
    pub frequencies: BTreeMap<String, [f64; 2]>,
    #[serde(default)]
    pub stability: Option<StabilitySpec>,
}
fn paper_windows() -> BTreeMap<String, [f64; 2]> {
    [("1L", [0.6, 0.8]), ("1F", [1.08, 1.18]), ("1T", [2.5, 6.5])]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect()
}
impl Default for ConstraintSpec {
    fn default() -> Self {
        Self {
            frequencies: paper_windows(),
            stability: Some(StabilitySpec {
                modes: lag_mode(),
                margin: DampingMargin::default(),
            }),
        }
    }
}

/// How the optimizer gets its gradients.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum GradientMethod {
    /// The exact chain-rule sensitivities of [`crate::sensitivity`] (default).
    #[default]
    Exact,
    /// Central differences of complete analyses with step `fd_step_deg` (for checks and
    /// debugging: 2n extra analyses per cycle).
    FiniteDifference,
}

/// Optimizer settings of the job.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OptimizerSpec {
    pub max_cycles: usize,
    pub initial_move_limit_deg: f64,
    pub move_limit_factor: f64,
    /// A design counts as feasible when every g ≤ this (CONMIN-style constraint thickness).
    pub feasibility_tolerance: f64,
    /// Stability constraints with g below this get no exact gradient (modeled as constant over
    /// the cycle, like CONMIN outside its active set); −∞ (any large negative) always computes it.
    pub constraint_gradient_threshold: f64,
    pub gradients: GradientMethod,
    pub fd_step_deg: f64,
}
impl Default for OptimizerSpec {
    fn default() -> Self {
        let s = SaoSettings::default();
        Self {
            max_cycles: s.max_cycles,
            initial_move_limit_deg: s.initial_move_limit,
            move_limit_factor: s.move_limit_factor,
            feasibility_tolerance: s.feasibility_tolerance,
            constraint_gradient_threshold: -0.5,
            gradients: GradientMethod::Exact,
            fd_step_deg: 0.5,
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct OptimizationMembers {
    design_variables: BTreeMap<String, VariableBounds>,
    #[serde(default)]
    constraints: ConstraintSpec,
    #[serde(default)]
    optimizer: OptimizerSpec,
}

/// A validated optimization job.
pub struct OptimizationPlan {
    analysis: Value,
    names: Vec<String>,
    x0: Vec<f64>,
    space: DesignSpace,
    constraints: ConstraintSpec,
    optimizer: OptimizerSpec,
    /// The sizes of one analysis, for the cost estimate.
    analysis_size: crate::job::cost::AnalysisSize,
}

impl OptimizationPlan {
    /// The sizes that drive this optimization's cost ([`crate::job::cost`]).
    pub fn size(&self) -> crate::job::cost::OptimizationSize {
        let constraints = 2 * self.constraints.frequencies.len()
            + self
                .constraints
                .stability
                .as_ref()
                .map_or(0, |s| s.modes.len());
        crate::job::cost::OptimizationSize {
            analysis: self.analysis_size,
            max_cycles: self.optimizer.max_cycles,
            design_variables: self.names.len(),
            constraints,
            finite_difference: self.optimizer.gradients == GradientMethod::FiniteDifference,
            starts: 1,
        }
    }
}

const OPT_MEMBERS: [&str; 3] = ["design_variables", "constraints", "optimizer"];

/// Split the job into its analysis document and the optimization members, and validate both.
pub fn plan(spec: &Value) -> Result<OptimizationPlan, ValidationErrors> {
    let Some(obj) = spec.as_object() else {
        return Err(ValidationErrors::single("", "a job must be a JSON object"));
    };
    let mut opt = Map::new();
    let mut analysis = obj.clone();
    for k in OPT_MEMBERS {
        if let Some(v) = analysis.remove(k) {
            opt.insert(k.into(), v);
        }
    }
    analysis.insert("kind".into(), json!("analysis"));
    let members: OptimizationMembers = from_value(&Value::Object(opt))?;
    let analysis = Value::Object(analysis);
    let mut e = ValidationErrors::new();
    if members.design_variables.is_empty() {
        e.push("/design_variables", "name at least one design variable");
    }
    let current = analysis
        .pointer("/blade/spar/design_variables")
        .and_then(Value::as_object);
    let mut names = Vec::new();
    let mut x0 = Vec::new();
    let mut lower = Vec::new();
    let mut upper = Vec::new();
    for (name, b) in &members.design_variables {
        let path = format!("/design_variables/{}", crate::spec::escape_token(name));
        match current.and_then(|m| m.get(name)).and_then(Value::as_f64) {
            Some(v)
                if b.lower.is_finite() && b.upper.is_finite() && b.lower <= v && v <= b.upper =>
            {
                names.push(name.clone());
                x0.push(v);
                lower.push(b.lower);
                upper.push(b.upper);
            }
            Some(v) => e.push(
                path,
                format!(
                    "the start value {v} (blade.spar.design_variables) is outside [lower, upper]"
                ),
            ),
            None => e.push(
                path,
                "not declared in blade.spar.design_variables (its start value)",
            ),
        }
    }
    let o = &members.optimizer;
    if !(1..=100).contains(&o.max_cycles) {
        e.push("/optimizer/max_cycles", "must be between 1 and 100");
    }
    if !(o.feasibility_tolerance.is_finite() && (0.0..=0.1).contains(&o.feasibility_tolerance)) {
        e.push("/optimizer/feasibility_tolerance", "must be in [0, 0.1]");
    }
    if o.constraint_gradient_threshold.is_nan() || o.constraint_gradient_threshold > 0.0 {
        e.push(
            "/optimizer/constraint_gradient_threshold",
            "must be a number ≤ 0",
        );
    }
    if !(o.fd_step_deg.is_finite() && o.fd_step_deg > 0.0 && o.fd_step_deg <= 5.0) {
        e.push("/optimizer/fd_step_deg", "must be in (0, 5] degrees");
    }
    for (mode, [lo, hi]) in &members.constraints.frequencies {
        if !(lo.is_finite() && hi.is_finite() && *lo > 0.0 && lo < hi) {
            e.push(
                format!("/constraints/frequencies/{mode}"),
                "needs 0 < lower < upper (/rev)",
            );
        }
    }
    if let Some(s) = &members.constraints.stability {
        if let Err(v) = s.margin.validate() {
            e.extend(v.prefixed("/constraints/stability/margin"));
        }
    }
    e.into_result()?;
    let (job, case, _) = crate::spec::analysis::case_from_job(&analysis)?;
    let analysis_size = crate::spec::analysis::analysis_size(&job, &case);
    let space = DesignSpace::new(names.clone(), lower, upper)
        .map_err(|err| ValidationErrors::single("/design_variables", err.to_string()))?;
    Ok(OptimizationPlan {
        analysis,
        names,
        x0,
        space,
        constraints: members.constraints,
        optimizer: members.optimizer,
        analysis_size,
    })
}

/// The analysis document with the design variables set to `design` (degrees).
fn with_design<'a>(
    analysis: &Value,
    design: impl IntoIterator<Item = (&'a String, &'a f64)>,
) -> Value {
    let mut doc = analysis.clone();
    if let Some(Value::Object(m)) = doc.pointer_mut("/blade/spar/design_variables") {
        for (n, v) in design {
            m.insert(n.clone(), json!(v));
        }
    }
    doc
}

/// One complete analysis at a design: J, the named constraints and, with exact gradients,
/// their derivatives per degree of each optimized variable.
struct Point {
    objective: f64,
    constraints: Vec<(String, f64)>,
    gradients: Option<(Vec<f64>, Vec<Vec<f64>>)>,
    /// The converged trim, to start the next design's trim from.
    trim: TrimStart,
}

/// J and the named constraints of one complete analysis at design x (degrees), with their exact
/// gradients (§9) when `with_gradients`.
fn analyse(
    plan: &OptimizationPlan,
    x: &[f64],
    with_gradients: bool,
    start: Option<&TrimStart>,
    cancel: &crate::cancel::CancelFlag,
) -> Result<Point, ProblemError> {
    let doc = with_design(&plan.analysis, plan.names.iter().zip(x));
    let (job, mut case, nd) =
        crate::spec::analysis::case_from_job(&doc).map_err(|e| ProblemError::new(e.to_string()))?;
    case.cancel = cancel.clone();
    if plan.optimizer.gradients == GradientMethod::FiniteDifference {
        // Tight trim so finite differences of trimmed quantities are not solver noise (§9.5).
        case.settings.trim.tolerance = case.settings.trim.tolerance.min(1e-9);
    }
    let fail = |e: crate::analysis::AnalysisError| ProblemError::new(format!("{}: {e}", e.code()));
    let (model, modes, parts) =
        modal_model_cancellable(&case.blade, &case.settings, &case.cancel).map_err(fail)?;
    let trimmed = trimmed_response_from(&case, &model, start).map_err(fail)?;
    // The Floquet sensitivities are most of a gradient's cost: compute them only when a
    // stability constraint is near active (g ≥ the threshold), as CONMIN differentiates only its
    // active set; further away the constraint is modeled as constant over the cycle (zero
    // gradient, and the true analysis at the next point still checks it).
    let plain_floquet = match &plan.constraints.stability {
        Some(_) if with_gradients => Some(stability(&case, &model, &trimmed).map_err(fail)?),
        _ => None,
    };
    let wants_stability = match (&plan.constraints.stability, &plain_floquet) {
        (Some(spec), Some(floquet)) => spec.modes.iter().any(|mode| {
            floquet
                .iter()
                .filter(|m| &m.mode == mode)
                .filter_map(|m| evaluate_constraint(&spec.margin, m, None).ok())
                .any(|c| c.g >= plan.optimizer.constraint_gradient_threshold)
        }),
        _ => false,
    };
    let sens = if with_gradients {
        let all = job
            .blade
            .stiffness_derivatives(&nd, case.blade.n_elements())
            .map_err(|e| ProblemError::new(e.to_string()))?;
        // The optimized variables, in the optimizer's order.
        let derivs =
            plan.names
                .iter()
                .map(|n| {
                    all.iter().find(|(m, _)| m == n).cloned().ok_or_else(|| {
                        ProblemError::new(format!("no stiffness derivative for {n}"))
                    })
                })
                .collect::<Result<Vec<_>, _>>()?;
        // An exact derivative can fail to exist (a repeated frequency, a defective Floquet
        // multiplier where two real multipliers meet): then this design's gradient falls back
        // to central differences in `evaluate` instead of failing the optimization.
        match analysis_sensitivities(
            &case,
            &model,
            &modes,
            &parts,
            &trimmed,
            &derivs,
            wants_stability,
        ) {
            Ok(s) => Some(s),
            Err(e) => {
                tracing::warn!(
                    error = %e,
                    "exact gradient unavailable at this design; using central differences"
                );
                None
            }
        }
    } else {
        None
    };
    let n = plan.names.len();
    let mut g = Vec::new();
    let mut dg = Vec::new();
    for (mode, [lo, hi]) in &plan.constraints.frequencies {
        let i = modes.labels.iter().position(|l| l == mode).ok_or_else(|| {
            ProblemError::new(format!("mode {mode} not found among {:?}", modes.labels))
        })?;
        let w = modes.frequencies[i];
        g.push((format!("{mode}_lower"), 1.0 - w / lo));
        g.push((format!("{mode}_upper"), w / hi - 1.0));
        if let Some(s) = &sens {
            let dw = &s.frequencies[i].1;
            dg.push(dw.iter().map(|d| -d / lo).collect::<Vec<_>>());
            dg.push(dw.iter().map(|d| d / hi).collect());
        }
    }
    if let Some(spec) = &plan.constraints.stability {
        let (floquet, floquet_sens) = match sens.as_ref().and_then(|s| s.stability.as_ref()) {
            Some(st) => (st.modes.clone(), Some(&st.sensitivities)),
            None => match plain_floquet {
                Some(f) => (f, None),
                None => (stability(&case, &model, &trimmed).map_err(fail)?, None),
            },
        };
        for mode in &spec.modes {
            let (k, m) = floquet
                .iter()
                .enumerate()
                .filter(|(_, m)| &m.mode == mode)
                .max_by(|a, b| a.1.real_part.total_cmp(&b.1.real_part))
                .ok_or_else(|| ProblemError::new(format!("Floquet mode {mode} not identified")))?;
            let c = evaluate_constraint(&spec.margin, m, floquet_sens.map(|s| &s[k]))
                .map_err(|e| ProblemError::new(e.to_string()))?;
            g.push((format!("{mode}_damping"), c.g));
            if sens.is_some() {
                dg.push(c.gradient.unwrap_or_else(|| vec![0.0; n]));
            }
        }
    }
    let trim = TrimStart {
        unknowns: trimmed.trim_unknowns(),
        xi: trimmed.response.xi(),
        jacobian: sens.as_ref().map(|s| s.trim_jacobian.clone()),
        response_tangent: sens.as_ref().map(|s| s.response_tangent.clone()),
        // The FET factorization belongs to this design's modal model; the next design has
        // another basis, so it starts with a fresh one (the tangents carry over well).
        factor: None,
    };
    Ok(Point {
        objective: trimmed.objective,
        constraints: g,
        gradients: sens.map(|s| (s.objective, dg)),
        trim,
    })
}

struct RotorProblem<'a> {
    plan: &'a OptimizationPlan,
    /// The last converged trim with its exact Jacobian: each design's trim starts from its
    /// neighbour's (a few analyses instead of a cold start's dozen).
    start: Option<TrimStart>,
    /// Read inside every analysis.
    cancel: crate::cancel::CancelFlag,
}

impl Problem for RotorProblem<'_> {
    fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation, ProblemError> {
        let exact = self.plan.optimizer.gradients == GradientMethod::Exact;
        let point = analyse(self.plan, x, exact, self.start.as_ref(), &self.cancel)?;
        self.start = Some(point.trim.clone());
        let (dj, dg) = match point.gradients {
            Some(grads) => grads,
            None => {
                // Central differences of complete analyses (the switchable fallback, §9.5).
                let h = self.plan.optimizer.fd_step_deg;
                let n = x.len();
                let m = point.constraints.len();
                let mut dj = vec![0.0; n];
                let mut dg = vec![vec![0.0; n]; m];
                for i in 0..n {
                    let mut xp = x.to_vec();
                    let mut xm = x.to_vec();
                    xp[i] += h;
                    xm[i] -= h;
                    let p = analyse(self.plan, &xp, false, self.start.as_ref(), &self.cancel)?;
                    let q = analyse(self.plan, &xm, false, self.start.as_ref(), &self.cancel)?;
                    dj[i] = (p.objective - q.objective) / (2.0 * h);
                    for (k, row) in dg.iter_mut().enumerate() {
                        row[i] = (p.constraints[k].1 - q.constraints[k].1) / (2.0 * h);
                    }
                }
                (dj, dg)
            }
        };
        let g = point.constraints;
        Ok(Evaluation {
            objective: point.objective,
            constraint_names: g.iter().map(|(n, _)| n.clone()).collect(),
            constraints: g.into_iter().map(|(_, v)| v).collect(),
            objective_gradient: dj,
            constraint_gradients: dg,
        })
    }
}

/// Bridges the optimizer's observer to the job observer (storage, progress, cancellation).
struct Bridge<'a> {
    job: &'a mut dyn JobObserver,
    /// The constraint-gradient threshold when gradients are exact.
    exact_threshold: Option<f64>,
    /// Every record as stored (with wall time and the gradient model), by iteration.
    records: BTreeMap<usize, Value>,
    max_cycles: usize,
    skip_through: Option<u64>,
    cancelled: bool,
    error: Option<JobError>,
}

impl Observer for Bridge<'_> {
    fn on_iteration(
        &mut self,
        record: &IterationRecord,
        state: &OptimizerState,
    ) -> Result<(), ObserverStop> {
        let i = record.iteration as u64;
        let mut rec = crate::json::to_value(record);
        if record.wall_time_s.is_none() {
            if let Some(t) = self.job.elapsed_s() {
                rec["wall_time_s"] = serde_json::json!(t);
            }
        }
        if let Some(threshold) = self.exact_threshold {
            // Which stored gradients are the constant model rather than computed.
            let constant: Vec<&String> = record
                .constraints
                .iter()
                .filter(|(name, g)| name.ends_with("_damping") && **g < threshold)
                .map(|(name, _)| name)
                .collect();
            rec["gradients_modeled_constant"] = serde_json::json!(constant);
        }
        self.records.insert(record.iteration, rec.clone());
        if self.skip_through.is_none_or(|s| i > s) {
            let st = crate::json::to_value(state);
            if let Err(e) = self.job.on_iteration(i, &rec, &st) {
                self.error = Some(e.into());
                return Err(ObserverStop {
                    reason: "the job observer refused the record".into(),
                });
            }
        }
        self.job.on_progress(
            ((record.iteration + 1) as f64 / (self.max_cycles + 1) as f64).min(1.0),
            &format!("cycle {}: J = {:.5e}", record.iteration, record.objective),
        );
        if self.job.is_cancelled() {
            self.cancelled = true;
            return Err(ObserverStop {
                reason: "cancelled".into(),
            });
        }
        Ok(())
    }
}

/// Run an optimization job; `resume` continues from a stored optimizer state.
pub fn run_optimization_job(
    spec: &Value,
    resume: Option<crate::job::ResumeFrom>,
    observer: &mut dyn JobObserver,
) -> Result<Value, JobError> {
    let plan = plan(spec)?;
    let settings = SaoSettings {
        max_cycles: plan.optimizer.max_cycles,
        initial_move_limit: plan.optimizer.initial_move_limit_deg,
        move_limit_factor: plan.optimizer.move_limit_factor,
        feasibility_tolerance: plan.optimizer.feasibility_tolerance,
        ..SaoSettings::default()
    };
    let skip_through = resume.as_ref().map(|r| r.iteration);
    let cancel = observer.cancel_flag();
    let mut bridge = Bridge {
        job: observer,
        exact_threshold: (plan.optimizer.gradients == GradientMethod::Exact)
            .then_some(plan.optimizer.constraint_gradient_threshold),
        max_cycles: settings.max_cycles,
        skip_through,
        cancelled: false,
        error: None,
        records: BTreeMap::new(),
    };
    let problem = RotorProblem {
        plan: &plan,
        start: None,
        cancel: cancel.clone(),
    };
    let outcome = match resume {
        Some(r) => {
            let state: OptimizerState =
                serde_json::from_value(r.state).map_err(|e| JobError::Numerical {
                    code: "resume-state-invalid".into(),
                    message: format!("stored optimizer state cannot be read: {e}"),
                    details: json!({}),
                })?;
            sao::resume(problem, state, RunOptions::new(&mut bridge))
        }
        None => sao::run(
            problem,
            &plan.space,
            &plan.x0,
            &settings,
            RunOptions::new(&mut bridge),
        ),
    };
    if let Some(e) = bridge.error.take() {
        return Err(e);
    }
    if bridge.cancelled || cancel.is_raised() {
        return Err(JobError::Cancelled);
    }
    let result = outcome.map_err(|e| JobError::Numerical {
        code: "optimization-failed".into(),
        message: e.to_string(),
        details: json!({}),
    })?;
    let optimum_doc = with_design(&plan.analysis, &result.design);
    let analysis = crate::analysis::run_analysis_job(&optimum_doc, &cancel)?;
    Ok(json!({
        "status": result.termination,
        "optimum": {"design": crate::json::to_value(&result.design), "analysis": analysis},
        "iterations": result
            .records
            .iter()
            .map(|r| {
                bridge
                    .records
                    .get(&r.iteration)
                    .cloned()
                    .unwrap_or_else(|| crate::json::to_value(r))
            })
            .collect::<Vec<_>>(),
        "gradients": match plan.optimizer.gradients {
            GradientMethod::Exact => "exact (chain rule, implicit FET/trim and Floquet derivatives)",
            GradientMethod::FiniteDifference => "central finite differences of the trimmed analysis",
        },
        "message": result.message,
    }))
}
