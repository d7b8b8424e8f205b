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

/// Which optimizer runs the job.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OptimizerMethod {
    /// Trust-region SQP with a BFGS Lagrangian Hessian ([`crate::optimize::sqp`]); the move
    /// limit is its trust region (default: it reaches the Kuhn–Tucker points the paper's method
    /// stops short of, docs/optimizer.md).
    #[default]
    Sqp,
    /// The paper's sequential approximate optimization with move limits and feasible
    /// directions ([`crate::optimize::sao`]), for reproduction.
    Paper,
}

/// The starts of a multi-start run: how many (the document's design and a seeded space-filling
/// set), or the designs themselves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum StartsSpec {
    Count(usize),
    Designs(Vec<BTreeMap<String, f64>>),
}

impl Default for StartsSpec {
    fn default() -> Self {
        StartsSpec::Count(1)
    }
}

/// Most starts of one optimization job.
pub const MAX_STARTS: usize = 64;

/// Optimizer settings of the job.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OptimizerSpec {
    pub method: OptimizerMethod,
    /// Cycles of the paper's method (default 15) or SQP iterations (default 60).
    pub max_cycles: Option<usize>,
    /// The first move limit (the paper's method) or trust radius (SQP), degrees.
    pub initial_move_limit_deg: f64,
    pub move_limit_factor: f64,
    /// A design counts as feasible when every g ≤ this (the paper's method: its CONMIN-style
    /// thickness, default 0.005; SQP: default 1e-6).
    pub feasibility_tolerance: Option<f64>,
    /// The Kuhn–Tucker residual (relative decrease of J still available per degree) below
    /// which a design counts as converged (default 1e-4).
    pub kkt_tolerance: f64,
    /// Stability constraints with g below this get no exact gradient (modeled as constant over
    /// the cycle, like CONMIN outside its active set); −∞ (any large negative) always computes it.
    pub constraint_gradient_threshold: f64,
    pub gradients: GradientMethod,
    pub fd_step_deg: f64,
    /// Independent starts. SQP default: the document's design and the 2ⁿ corners of the box
    /// pulled a ninth of the way in (at most 16), since the rotor problem has several local
    /// optima and its best designs sit at 0° and 90° (docs/optimizer.md); the paper's method 1.
    pub starts: Option<StartsSpec>,
    /// Seed of the space-filling starts.
    pub seed: u64,
    /// Search a balanced ply angle (as many +θ as −θ plies in every wall it appears in) over
    /// [0, upper] only: the membrane model makes J even in it. Default: true for SQP, false for
    /// the paper's method (its path reproduces the paper's, over the whole box).
    pub use_symmetry: Option<bool>,
}
impl Default for OptimizerSpec {
    fn default() -> Self {
        let s = SaoSettings::default();
        Self {
            method: OptimizerMethod::default(),
            max_cycles: None,
            initial_move_limit_deg: s.initial_move_limit,
            move_limit_factor: s.move_limit_factor,
            feasibility_tolerance: None,
            kkt_tolerance: crate::optimize::KktSettings::default().tolerance,
            constraint_gradient_threshold: -0.5,
            gradients: GradientMethod::Exact,
            fd_step_deg: 0.5,
            starts: None,
            seed: 0,
            use_symmetry: None,
        }
    }
}

impl OptimizerSpec {
    /// The cycle (paper) or iteration (SQP) limit.
    pub fn cycles(&self) -> usize {
        self.max_cycles.unwrap_or(match self.method {
            OptimizerMethod::Paper => SaoSettings::default().max_cycles,
            OptimizerMethod::Sqp => crate::optimize::SqpSettings::default().max_iterations,
        })
    }
    /// The feasibility tolerance of the method.
    pub fn feasibility(&self) -> f64 {
        self.feasibility_tolerance.unwrap_or(match self.method {
            OptimizerMethod::Paper => SaoSettings::default().feasibility_tolerance,
            OptimizerMethod::Sqp => {
                crate::optimize::SqpSettings::default()
                    .kkt
                    .feasibility_tolerance
            }
        })
    }
    /// The starts (by method when not given) for n design variables.
    pub fn starts(&self, n: usize) -> StartsSpec {
        self.starts.clone().unwrap_or(match self.method {
            OptimizerMethod::Sqp => StartsSpec::Count(1 + (1usize << n.min(4))),
            OptimizerMethod::Paper => StartsSpec::Count(1),
        })
    }
    fn kkt(&self) -> crate::optimize::KktSettings {
        crate::optimize::KktSettings {
            feasibility_tolerance: self.feasibility(),
            tolerance: self.kkt_tolerance,
            ..crate::optimize::KktSettings::default()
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
    space: DesignSpace,
    /// The starting designs (the first is the document's own), in the search space.
    starts: Vec<Vec<f64>>,
    /// The variables searched over [0, upper] by symmetry.
    symmetric: Vec<String>,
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
            max_cycles: self.optimizer.cycles(),
            design_variables: self.names.len(),
            constraints,
            finite_difference: self.optimizer.gradients == GradientMethod::FiniteDifference,
            starts: self.starts.len(),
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
    if !(1..=200).contains(&o.cycles()) {
        e.push("/optimizer/max_cycles", "must be between 1 and 200");
    }
    let f = o.feasibility();
    if !(f.is_finite() && (0.0..=0.1).contains(&f)) {
        e.push("/optimizer/feasibility_tolerance", "must be in [0, 0.1]");
    }
    if !(o.kkt_tolerance.is_finite() && o.kkt_tolerance > 0.0 && o.kkt_tolerance <= 0.1) {
        e.push("/optimizer/kkt_tolerance", "must be in (0, 0.1]");
    }
    if !(o.initial_move_limit_deg.is_finite()
        && o.initial_move_limit_deg > 0.0
        && o.initial_move_limit_deg <= 90.0)
    {
        e.push(
            "/optimizer/initial_move_limit_deg",
            "must be in (0, 90] degrees",
        );
    }
    if !(o.move_limit_factor > 0.0 && o.move_limit_factor <= 1.0) {
        e.push("/optimizer/move_limit_factor", "must be in (0, 1]");
    }
    match &o.starts(members.design_variables.len()) {
        StartsSpec::Count(k) if !(1..=MAX_STARTS).contains(k) => e.push(
            "/optimizer/starts",
            format!("must be between 1 and {MAX_STARTS}"),
        ),
        StartsSpec::Designs(list) if list.is_empty() || list.len() > MAX_STARTS => e.push(
            "/optimizer/starts",
            format!("give 1 to {MAX_STARTS} designs"),
        ),
        _ => {}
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
    // Symmetry: a balanced angle searched over [0, upper] when its bounds are symmetric.
    let fold = members
        .optimizer
        .use_symmetry
        .unwrap_or(members.optimizer.method == OptimizerMethod::Sqp);
    let symmetric: Vec<String> = if fold {
        let balanced = balanced_variables(analysis.pointer("/blade/spar"));
        names
            .iter()
            .enumerate()
            .filter(|(i, n)| balanced.contains(*n) && lower[*i] == -upper[*i] && upper[*i] > 0.0)
            .map(|(_, n)| n.clone())
            .collect()
    } else {
        Vec::new()
    };
    for (i, n) in names.iter().enumerate() {
        if symmetric.contains(n) {
            lower[i] = 0.0;
            x0[i] = x0[i].abs();
        }
    }
    let space = DesignSpace::new(names.clone(), lower, upper)
        .map_err(|err| ValidationErrors::single("/design_variables", err.to_string()))?;
    let starts = start_designs(&members.optimizer, &space, &names, &symmetric, &x0)?;
    Ok(OptimizationPlan {
        analysis,
        names,
        space,
        starts,
        symmetric,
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

/// The serializable form of a [`TrimStart`]: what a resumed optimization needs to start its
/// next trim exactly where the uninterrupted run would have (matrices column-major).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrimStartState {
    unknowns: Vec<f64>,
    xi: Vec<f64>,
    jacobian: Option<(usize, usize, Vec<f64>)>,
    response_tangent: Option<(usize, usize, Vec<f64>)>,
}

impl TrimStartState {
    fn of(t: &TrimStart) -> Self {
        let mat = |m: &nalgebra::DMatrix<f64>| (m.nrows(), m.ncols(), m.as_slice().to_vec());
        Self {
            unknowns: t.unknowns.clone(),
            xi: t.xi.as_slice().to_vec(),
            jacobian: t.jacobian.as_ref().map(mat),
            response_tangent: t.response_tangent.as_ref().map(mat),
        }
    }
    fn restore(&self) -> TrimStart {
        let mat =
            |(r, c, v): &(usize, usize, Vec<f64>)| nalgebra::DMatrix::from_column_slice(*r, *c, v);
        TrimStart {
            unknowns: self.unknowns.clone(),
            xi: nalgebra::DVector::from_column_slice(&self.xi),
            jacobian: self.jacobian.as_ref().map(mat),
            response_tangent: self.response_tangent.as_ref().map(mat),
            factor: None,
        }
    }
}

/// The converged trim of the last analysis, shared by the problem (which writes it) and the
/// bridge (which stores it with every record's resume state).
type SharedTrim = std::rc::Rc<std::cell::RefCell<Option<TrimStart>>>;

struct RotorProblem<'a> {
    plan: &'a OptimizationPlan,
    /// The last converged trim with its exact Jacobian: each design's trim starts from its
    /// neighbour's (a few analyses instead of a cold start's dozen).
    start: SharedTrim,
    /// Read inside every analysis.
    cancel: crate::cancel::CancelFlag,
}

impl Problem for RotorProblem<'_> {
    fn evaluate(&mut self, x: &[f64]) -> Result<Evaluation, ProblemError> {
        let exact = self.plan.optimizer.gradients == GradientMethod::Exact;
        let warm = self.start.borrow().clone();
        let point = analyse(self.plan, x, exact, warm.as_ref(), &self.cancel)?;
        *self.start.borrow_mut() = Some(point.trim.clone());
        let warm = self.start.borrow().clone();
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
                    let p = analyse(self.plan, &xp, false, warm.as_ref(), &self.cancel)?;
                    let q = analyse(self.plan, &xm, false, warm.as_ref(), &self.cancel)?;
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

/// What a resumed optimization job continues from: the start in progress, its method's state,
/// the warm trim, and the outcome of the starts already finished.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct JobResumeState {
    method: OptimizerMethod,
    /// Index of the start the state belongs to.
    start: usize,
    /// Job iterations stored before this start's iteration 0.
    offset: u64,
    /// The method's state after the record ([`crate::optimize::OptimizerState`] or
    /// [`crate::optimize::SqpState`]).
    state: Value,
    trim: Option<TrimStartState>,
    finished: Vec<StartOutcome>,
}

/// The outcome of one start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartOutcome {
    pub start: usize,
    pub initial_design: BTreeMap<String, f64>,
    pub design: BTreeMap<String, f64>,
    /// J and max g at the start's end (absent when the start failed).
    pub objective: Option<f64>,
    pub max_constraint: Option<f64>,
    pub feasible: bool,
    /// The start's termination (absent when it failed: see `error`).
    pub termination: Option<crate::optimize::Termination>,
    /// Why the start failed (its first analysis could not be computed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    pub kkt: Option<crate::optimize::KktReport>,
    pub evaluations: u64,
    pub iterations: usize,
    pub message: String,
}

/// Bridges the optimizer's observer to the job observer (storage, progress, cancellation):
/// every record is stored as job iteration `offset + record.iteration`, tagged with its start.
struct Bridge<'a> {
    job: &'a mut dyn JobObserver,
    /// The constraint-gradient threshold when gradients are exact.
    exact_threshold: Option<f64>,
    method: OptimizerMethod,
    start: usize,
    offset: u64,
    trim: SharedTrim,
    finished: Vec<StartOutcome>,
    /// Every record of this call, as stored.
    records: Vec<Value>,
    /// Job iterations in all (for the progress fraction).
    total: u64,
    /// Job iterations already stored (a resumed run reports only what follows).
    skip_through: Option<u64>,
    cancelled: bool,
    error: Option<JobError>,
}

impl<S: Serialize> Observer<S> for Bridge<'_> {
    fn on_iteration(&mut self, record: &IterationRecord, state: &S) -> Result<(), ObserverStop> {
        let i = self.offset + record.iteration as u64;
        let mut record = record.clone();
        record.start = Some(self.start);
        let mut rec = crate::json::to_value(&record);
        rec["iteration"] = json!(i);
        rec["start_iteration"] = json!(record.iteration);
        if record.wall_time_s.is_none() {
            if let Some(t) = self.job.elapsed_s() {
                rec["wall_time_s"] = json!(t);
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
            rec["gradients_modeled_constant"] = json!(constant);
        }
        self.records.push(rec.clone());
        if self.skip_through.is_none_or(|s| i > s) {
            let resume = JobResumeState {
                method: self.method,
                start: self.start,
                offset: self.offset,
                state: crate::json::to_value(state),
                trim: self.trim.borrow().as_ref().map(TrimStartState::of),
                finished: self.finished.clone(),
            };
            if let Err(e) = self
                .job
                .on_iteration(i, &rec, &crate::json::to_value(&resume))
            {
                self.error = Some(e.into());
                return Err(ObserverStop {
                    reason: "the job observer refused the record".into(),
                });
            }
        }
        self.job.on_progress(
            ((i + 1) as f64 / self.total.max(1) as f64).min(0.99),
            &format!(
                "start {} iteration {}: J = {:.5e}",
                self.start, record.iteration, record.objective
            ),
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

/// The variables that appear only in balanced pairs: in every wall of the spar, as many plies
/// at +θ as at −θ. The section stage uses the walls' membrane stiffness (PHYSICS.md §2.3),
/// which depends on the multiset of ply angles only, so flipping such a variable's sign leaves
/// the whole analysis unchanged, and J, g are even in it.
fn balanced_variables(spar: Option<&Value>) -> std::collections::BTreeSet<String> {
    use crate::section::notation::PlyAngle;
    let mut seen = std::collections::BTreeSet::new();
    let mut unbalanced = std::collections::BTreeSet::new();
    let Some(spar) =
        spar.and_then(|s| serde_json::from_value::<crate::section::spec::SparSpec>(s.clone()).ok())
    else {
        return seen;
    };
    for w in crate::section::box_beam::WallId::ALL {
        let Ok(plies) = crate::section::spec::wall_plies(spar.walls.get(w), "") else {
            return std::collections::BTreeSet::new();
        };
        let mut count: BTreeMap<String, i64> = BTreeMap::new();
        for p in plies {
            if let PlyAngle::Variable { name, sign } = p {
                seen.insert(name.clone());
                *count.entry(name).or_default() += if sign > 0.0 { 1 } else { -1 };
            }
        }
        unbalanced.extend(count.into_iter().filter(|(_, c)| *c != 0).map(|(n, _)| n));
    }
    seen.retain(|n| !unbalanced.contains(n));
    seen
}

/// A deterministic pseudo-random stream (SplitMix64, Steele, Lea & Flood 2014): the starts of a
/// seed are the same on every machine and in every version.
struct SplitMix(u64);

impl SplitMix {
    fn next_unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The starting designs: the document's own first, then the requested designs, or, for a
/// count, the corners of the search box pulled a ninth of the way in (a two-level factorial:
/// the rotor's best designs sit at the 0°/90° faces, where a balanced angle's gradient vanishes
/// by symmetry, so the corners themselves would not move), chosen by the seed when there are
/// more corners than starts, and a seeded Latin hypercube (McKay, Beckman & Conover 1979) for
/// any starts beyond the corners.
fn start_designs(
    o: &OptimizerSpec,
    space: &DesignSpace,
    names: &[String],
    symmetric: &[String],
    x0: &[f64],
) -> Result<Vec<Vec<f64>>, ValidationErrors> {
    let n = names.len();
    let mut starts = vec![x0.to_vec()];
    match &o.starts(n) {
        StartsSpec::Count(k) => {
            let extra = k.saturating_sub(1);
            let mut rng = SplitMix(o.seed ^ 0x005E_ED0F_5EED);
            let inset = |i: usize, high: bool| {
                let (lo, hi) = (space.lower[i], space.upper[i]);
                if high {
                    hi - (hi - lo) / 9.0
                } else {
                    lo + (hi - lo) / 9.0
                }
            };
            let corners = if n < 20 { 1usize << n } else { usize::MAX };
            let mut chosen: Vec<usize> = if extra >= corners {
                (0..corners).collect()
            } else {
                // A seeded choice of `extra` distinct corners (partial Fisher–Yates).
                let pool = corners.min(1 << 16);
                let mut idx: Vec<usize> = (0..pool).collect();
                for a in 0..extra.min(pool) {
                    let b = a + (rng.next_unit() * (pool - a) as f64) as usize;
                    idx.swap(a, b.min(pool - 1));
                }
                idx.truncate(extra.min(pool));
                idx
            };
            chosen.sort_unstable();
            for c in &chosen {
                starts.push((0..n).map(|i| inset(i, (c >> i) & 1 == 1)).collect());
            }
            let lhs = extra.saturating_sub(chosen.len());
            if lhs > 0 {
                // One permutation of the strata per variable, a random point in each stratum.
                let mut columns: Vec<Vec<f64>> = Vec::with_capacity(n);
                for i in 0..n {
                    let mut strata: Vec<usize> = (0..lhs).collect();
                    for a in (1..lhs).rev() {
                        let b = (rng.next_unit() * (a + 1) as f64) as usize;
                        strata.swap(a, b.min(a));
                    }
                    let (lo, hi) = (space.lower[i], space.upper[i]);
                    columns.push(
                        strata
                            .into_iter()
                            .map(|s| lo + (hi - lo) * (s as f64 + rng.next_unit()) / lhs as f64)
                            .collect(),
                    );
                }
                starts.extend((0..lhs).map(|k| columns.iter().map(|c| c[k]).collect::<Vec<f64>>()));
            }
        }
        StartsSpec::Designs(list) => {
            let mut e = ValidationErrors::new();
            for (k, d) in list.iter().enumerate() {
                let mut x = Vec::with_capacity(names.len());
                for (i, n) in names.iter().enumerate() {
                    let path = format!("/optimizer/starts/{k}/{}", crate::spec::escape_token(n));
                    match d.get(n) {
                        Some(v) if v.is_finite() => {
                            let v = if symmetric.contains(n) { v.abs() } else { *v };
                            if v < space.lower[i] || v > space.upper[i] {
                                e.push(path, format!("{v} is outside the bounds"));
                            }
                            x.push(v);
                        }
                        _ => e.push(path, "give a finite value for every design variable"),
                    }
                }
                if let Some(extra) = d.keys().find(|k| !names.contains(k)) {
                    e.push(
                        format!("/optimizer/starts/{k}/{}", crate::spec::escape_token(extra)),
                        "not a design variable of the job",
                    );
                }
                starts.push(x);
            }
            e.into_result()?;
            // The document's own start is the first listed design when the list is given.
            starts.remove(0);
        }
    }
    Ok(starts)
}

/// Designs that are the same local optimum: within 0.5° in every variable.
fn same_optimum(a: &BTreeMap<String, f64>, b: &BTreeMap<String, f64>) -> bool {
    a.iter()
        .all(|(k, v)| b.get(k).is_some_and(|w| (v - w).abs() <= 0.5))
}

/// Run an optimization job; `resume` continues from a stored state.
pub fn run_optimization_job(
    spec: &Value,
    resume: Option<crate::job::ResumeFrom>,
    observer: &mut dyn JobObserver,
) -> Result<Value, JobError> {
    let plan = plan(spec)?;
    let o = &plan.optimizer;
    let cancel = observer.cancel_flag();
    let invalid_state = |e: String| JobError::Numerical {
        code: "resume-state-invalid".into(),
        message: format!("stored optimizer state cannot be read: {e}"),
        details: json!({}),
    };
    let (history, resumed) = match resume {
        Some(r) => {
            let st: JobResumeState =
                serde_json::from_value(r.state).map_err(|e| invalid_state(e.to_string()))?;
            if st.method != o.method || st.start >= plan.starts.len() {
                return Err(invalid_state(
                    "it belongs to another method or start list".into(),
                ));
            }
            (r.history, Some((r.iteration, st)))
        }
        None => (Vec::new(), None),
    };
    let (first_start, mut finished, mut offset) = match &resumed {
        Some((_, st)) => (st.start, st.finished.clone(), st.offset),
        None => (0, Vec::new(), 0),
    };
    let per_start = o.cycles() as u64 + 1;
    let mut bridge = Bridge {
        job: observer,
        exact_threshold: (o.gradients == GradientMethod::Exact)
            .then_some(o.constraint_gradient_threshold),
        method: o.method,
        start: first_start,
        offset,
        trim: SharedTrim::default(),
        finished: finished.clone(),
        records: Vec::new(),
        total: per_start * plan.starts.len() as u64,
        skip_through: resumed.as_ref().map(|(i, _)| *i),
        cancelled: false,
        error: None,
    };
    let mut state_in = resumed.map(|(_, st)| st);
    for (k, x0) in plan.starts.iter().enumerate().skip(first_start) {
        bridge.start = k;
        bridge.offset = offset;
        bridge.finished = finished.clone();
        let trim: SharedTrim = SharedTrim::default();
        let saved = state_in.take();
        if let Some(t) = saved.as_ref().and_then(|s| s.trim.as_ref()) {
            *trim.borrow_mut() = Some(t.restore());
        }
        bridge.trim = trim.clone();
        let problem = RotorProblem {
            plan: &plan,
            start: trim,
            cancel: cancel.clone(),
        };
        let outcome = run_start(&plan, k, x0, problem, saved.map(|s| s.state), &mut bridge);
        if let Some(e) = bridge.error.take() {
            return Err(e);
        }
        if bridge.cancelled || cancel.is_raised() {
            return Err(JobError::Cancelled);
        }
        // A start that cannot run (its first analysis fails) is recorded and the others go on.
        let outcome = outcome.unwrap_or_else(|e| StartOutcome {
            start: k,
            initial_design: plan.names.iter().cloned().zip(x0.iter().copied()).collect(),
            design: plan.names.iter().cloned().zip(x0.iter().copied()).collect(),
            objective: None,
            max_constraint: None,
            feasible: false,
            termination: None,
            error: Some(e.to_string()),
            kkt: None,
            evaluations: history
                .iter()
                .chain(&bridge.records)
                .filter(|r| r["start"] == json!(k))
                .filter_map(|r| r["evaluations"].as_u64())
                .max()
                .unwrap_or(0),
            iterations: history
                .iter()
                .chain(&bridge.records)
                .filter(|r| r["start"] == json!(k))
                .count(),
            message: e.to_string(),
        });
        offset += outcome.iterations as u64;
        finished.push(outcome);
    }
    if finished.iter().all(|s| s.error.is_some()) {
        let first = finished
            .first()
            .and_then(|s| s.error.clone())
            .unwrap_or_default();
        return Err(JobError::Numerical {
            code: "optimization-failed".into(),
            message: format!("every start failed; the first: {first}"),
            details: json!({"starts": finished.len()}),
        });
    }
    // The best start: the feasible one with the lowest J, else the least infeasible.
    let rank = |s: &StartOutcome| {
        let v = if s.feasible {
            s.objective
        } else {
            s.max_constraint
        };
        (!s.feasible, v.unwrap_or(f64::INFINITY))
    };
    let best = finished
        .iter()
        .filter(|s| s.error.is_none())
        .min_by(|a, b| {
            rank(a)
                .partial_cmp(&rank(b))
                .unwrap_or(std::cmp::Ordering::Equal)
        })
        .cloned()
        .ok_or_else(|| invalid_state("no start ran".into()))?;
    let mut optima: Vec<Value> = Vec::new();
    let mut representatives: Vec<&StartOutcome> = Vec::new();
    let mut sorted: Vec<&StartOutcome> = finished.iter().filter(|s| s.feasible).collect();
    sorted.sort_by(|a, b| {
        rank(a)
            .partial_cmp(&rank(b))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    for s in sorted {
        match representatives
            .iter()
            .position(|r| same_optimum(&r.design, &s.design))
        {
            Some(p) => {
                if let Some(Value::Array(a)) = optima[p].get_mut("starts") {
                    a.push(json!(s.start));
                }
            }
            None => {
                representatives.push(s);
                optima.push(json!({
                    "design": crate::json::to_value(&s.design),
                    "objective": s.objective.map(crate::json::num),
                    "max_constraint": s.max_constraint.map(crate::json::num),
                    "termination": s.termination,
                    "starts": [s.start],
                }));
            }
        }
    }
    let optimum_doc = with_design(&plan.analysis, &best.design);
    let analysis = crate::analysis::run_analysis_job(&optimum_doc, &cancel)?;
    let mut iterations = history;
    iterations.extend(bridge.records);
    Ok(json!({
        "status": best.termination,
        "method": o.method,
        "optimum": {"design": crate::json::to_value(&best.design), "analysis": analysis,
                    "start": best.start, "kkt": crate::json::to_value(&best.kkt)},
        "iterations": iterations,
        "starts": crate::json::to_value(&finished),
        "optima": optima,
        "symmetric_variables": plan.symmetric,
        "gradients": match o.gradients {
            GradientMethod::Exact => "exact (chain rule, implicit FET/trim and Floquet derivatives)",
            GradientMethod::FiniteDifference => "central finite differences of the trimmed analysis",
        },
        "message": best.message,
    }))
}

/// Run (or resume) one start with the job's method.
fn run_start(
    plan: &OptimizationPlan,
    k: usize,
    x0: &[f64],
    problem: RotorProblem<'_>,
    saved: Option<Value>,
    bridge: &mut Bridge<'_>,
) -> Result<StartOutcome, crate::optimize::OptimizeError> {
    use crate::optimize::{sqp, OptimizeError};
    let o = &plan.optimizer;
    let bad = |e: serde_json::Error| OptimizeError::InvalidState(e.to_string());
    let named = |x: &[f64]| -> BTreeMap<String, f64> {
        plan.names.iter().cloned().zip(x.iter().copied()).collect()
    };
    let feasibility = o.feasibility();
    match o.method {
        OptimizerMethod::Sqp => {
            let settings = crate::optimize::SqpSettings {
                max_iterations: o.cycles(),
                initial_trust_radius: o.initial_move_limit_deg,
                max_trust_radius: (3.0 * o.initial_move_limit_deg).min(90.0),
                kkt: o.kkt(),
                ..crate::optimize::SqpSettings::default()
            };
            let options = sqp::SqpOptions {
                observer: bridge,
                clock: None,
            };
            let r = match saved {
                Some(v) => sqp::resume(problem, serde_json::from_value(v).map_err(bad)?, options)?,
                None => sqp::run(problem, &plan.space, x0, &settings, options)?,
            };
            Ok(StartOutcome {
                start: k,
                initial_design: named(x0),
                design: r.design,
                objective: Some(r.evaluation.objective),
                max_constraint: Some(r.evaluation.max_constraint()),
                feasible: r.evaluation.max_constraint() <= feasibility,
                termination: Some(r.termination),
                error: None,
                kkt: Some(r.kkt),
                evaluations: r.state.evaluations,
                iterations: r.state.iteration + 1,
                message: r.message,
            })
        }
        OptimizerMethod::Paper => {
            let settings = SaoSettings {
                max_cycles: o.cycles(),
                initial_move_limit: o.initial_move_limit_deg,
                move_limit_factor: o.move_limit_factor,
                feasibility_tolerance: feasibility,
                ..SaoSettings::default()
            };
            let r = match saved {
                Some(v) => sao::resume(
                    problem,
                    serde_json::from_value::<OptimizerState>(v).map_err(bad)?,
                    RunOptions::new(bridge),
                )?,
                None => sao::run(problem, &plan.space, x0, &settings, RunOptions::new(bridge))?,
            };
            let kkt = r.records.last().and_then(|rec| rec.kkt.clone());
            Ok(StartOutcome {
                start: k,
                initial_design: named(x0),
                design: r.design,
                objective: Some(r.evaluation.objective),
                max_constraint: Some(r.evaluation.max_constraint()),
                feasible: r.evaluation.max_constraint() <= feasibility,
                termination: Some(r.termination),
                error: None,
                kkt,
                evaluations: r.state.evaluations,
                iterations: r.state.cycle + 1,
                message: r.message,
            })
        }
    }
}
