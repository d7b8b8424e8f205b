//! Running one job document through the pipeline (DESIGN.md §3.2–3.3).
//!
//! This is the single entry point the CLI (`rotoropt run`) and the service workers share, so a
//! job gives the same result JSON wherever it runs. It is pure and synchronous: it reports
//! through a [`JobObserver`] (one call per stored iteration, progress, cancellation), and never
//! touches a clock, a thread or a database itself.
//!
//! Resuming: every [`JobObserver::on_iteration`] call carries the state needed to continue after
//! that iteration. A worker that takes over a job whose earlier worker died passes the last saved
//! `(iteration, state)` as [`ResumeFrom`] with the records stored before it, and the runner
//! continues with iteration + 1, so the stored history has no gap and no duplicate and the
//! result is the uninterrupted run's.

pub mod cost;
pub mod modes;

pub use cost::JobCost;

use crate::spec::sweep::{apply, SweepSpec, SweepTarget};
use crate::spec::{from_value, ValidationErrors};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

/// The last iteration a previous run stored, with the state saved alongside it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResumeFrom {
    pub iteration: u64,
    pub state: Value,
    /// Every record stored so far, in order: a resumed job's result holds the whole history,
    /// as an uninterrupted run's does.
    #[serde(default)]
    pub history: Vec<Value>,
}

/// Why an observer refused a record (e.g. the lease was lost): the runner stops at once.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct ObserverError(pub String);

/// Receives what a running job produces. The service implements it with database writes fenced
/// by the worker's lease; the CLI with a progress bar.
pub trait JobObserver {
    /// One record per iteration (a sweep point or an optimizer iteration), numbered from 0, with
    /// the resume state to store atomically beside it.
    fn on_iteration(
        &mut self,
        iteration: u64,
        record: &Value,
        resume_state: &Value,
    ) -> Result<(), ObserverError>;
    /// Progress in [0, 1] with a short message.
    fn on_progress(&mut self, fraction: f64, message: &str);
    /// Checked once per iteration; `true` stops the job with [`JobError::Cancelled`].
    fn is_cancelled(&self) -> bool;
    /// Seconds since the job (this attempt) started, when the caller keeps a clock: fills the
    /// records' wall time (the core never reads a clock itself).
    fn elapsed_s(&self) -> Option<f64> {
        None
    }
    /// The flag the pipeline reads inside long computations (between trim sweeps, around the
    /// Floquet analysis), raised together with [`Self::is_cancelled`]. The default is never
    /// raised: such an observer is asked only between iterations.
    fn cancel_flag(&self) -> crate::cancel::CancelFlag {
        crate::cancel::CancelFlag::never()
    }
}

/// An observer that records nothing and is never cancelled (synchronous evaluation).
#[derive(Debug, Default)]
pub struct NullObserver;

impl JobObserver for NullObserver {
    fn on_iteration(&mut self, _: u64, _: &Value, _: &Value) -> Result<(), ObserverError> {
        Ok(())
    }
    fn on_progress(&mut self, _: f64, _: &str) {}
    fn is_cancelled(&self) -> bool {
        false
    }
}

/// How a job can fail. `code()` is the stable kebab-case code the API reports.
#[derive(Debug, Clone, thiserror::Error)]
pub enum JobError {
    #[error("invalid job: {0}")]
    Invalid(ValidationErrors),
    #[error("cancelled")]
    Cancelled,
    /// A numerical failure (non-converged trim, NaN, …) with its diagnostics.
    #[error("{message}")]
    Numerical {
        code: String,
        message: String,
        details: Value,
    },
    #[error("observer stopped the job: {0}")]
    Observer(#[from] ObserverError),
}

impl JobError {
    pub fn code(&self) -> &str {
        match self {
            JobError::Invalid(_) => "validation-failed",
            JobError::Cancelled => "cancelled",
            JobError::Numerical { code, .. } => code,
            JobError::Observer(_) => "lease-lost",
        }
    }
    /// The stored and returned form: `{code, message, details}`.
    pub fn to_json(&self) -> Value {
        let details = match self {
            JobError::Invalid(v) => json!({ "errors": v.errors }),
            JobError::Numerical { details, .. } => details.clone(),
            _ => Value::Null,
        };
        json!({ "code": self.code(), "message": self.to_string(), "details": details })
    }

    /// A failure worth retrying on another worker (only lost leases: numerics are deterministic).
    pub fn is_retryable(&self) -> bool {
        matches!(self, JobError::Observer(_))
    }
}

impl From<ValidationErrors> for JobError {
    fn from(e: ValidationErrors) -> Self {
        JobError::Invalid(e)
    }
}

/// The job kinds this build runs.
pub const KINDS: &[&str] = &["section", "sweep", "modes", "analysis", "optimization"];

/// The `kind` of a job document, validated against [`KINDS`].
pub fn kind_of(spec: &Value) -> Result<String, ValidationErrors> {
    match spec.get("kind") {
        None => Err(ValidationErrors::single("/kind", "missing field `kind`")),
        Some(Value::String(k)) if KINDS.contains(&k.as_str()) => Ok(k.clone()),
        Some(Value::String(k)) => Err(ValidationErrors::single(
            "/kind",
            format!(
                "unknown job kind `{k}`; expected one of {}",
                KINDS.join(", ")
            ),
        )),
        Some(_) => Err(ValidationErrors::single("/kind", "must be a string")),
    }
}

/// A job document that passed validation: its kind (after the preset was resolved) and what
/// running it is estimated to cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Validated {
    pub kind: String,
    pub cost: JobCost,
}

/// Validate a job document without running it (the API calls this before queueing).
///
/// Validation is bounded work: the document's sizes are checked first
/// ([`crate::spec::limits`]), then it is parsed and its ranges checked, and the section
/// constants of its spar are evaluated (microseconds per ply). Nothing is solved: no modes, no
/// trim; a numerical failure is the worker's, reported as a failed job with its typed error.
pub fn validate(spec: &Value) -> Result<Validated, ValidationErrors> {
    crate::spec::limits::check_document(spec)?;
    let spec = &crate::spec::presets::resolve(spec)?;
    let kind = kind_of(spec)?;
    let cost = match kind.as_str() {
        "sweep" => {
            let plan = sweep_plan(spec)?;
            plan.point_cost.repeated(plan.values.len())
        }
        kind => validate_single(kind, spec)?,
    };
    Ok(Validated { kind, cost })
}

/// Run a job document to completion and return its result JSON.
pub fn run(
    spec: &Value,
    resume: Option<ResumeFrom>,
    observer: &mut dyn JobObserver,
) -> Result<Value, JobError> {
    crate::spec::limits::check_document(spec)?;
    let spec = &crate::spec::presets::resolve(spec)?;
    match kind_of(spec)?.as_str() {
        "sweep" => run_sweep(spec, resume, observer),
        "optimization" => crate::optimization::run_optimization_job(spec, resume, observer),
        kind => {
            if observer.is_cancelled() {
                return Err(JobError::Cancelled);
            }
            observer.on_progress(0.0, kind);
            let result = run_single(kind, spec, &observer.cancel_flag())?;
            observer.on_progress(1.0, "done");
            Ok(result)
        }
    }
}

/// The kinds a sweep may run at each grid point.
const SWEEPABLE: &[&str] = &["section", "modes", "analysis"];

/// A validated sweep: the per-point document, where the variable goes, and the grid.
struct SweepPlan {
    of: String,
    point: Value,
    target: SweepTarget,
    values: Vec<f64>,
    variable: String,
    /// The costlier of the first and last grid point.
    point_cost: JobCost,
}

fn sweep_plan(spec: &Value) -> Result<SweepPlan, ValidationErrors> {
    let Some(obj) = spec.as_object() else {
        return Err(ValidationErrors::single("", "a job must be a JSON object"));
    };
    let of = match obj.get("of") {
        Some(Value::String(k)) if SWEEPABLE.contains(&k.as_str()) => k.clone(),
        Some(Value::String(k)) => {
            return Err(ValidationErrors::single(
                "/of",
                format!(
                    "cannot sweep `{k}`; expected one of {}",
                    SWEEPABLE.join(", ")
                ),
            ))
        }
        Some(_) => return Err(ValidationErrors::single("/of", "must be a string")),
        None => return Err(ValidationErrors::single("/of", "missing field `of`")),
    };
    let sweep: SweepSpec = match obj.get("sweep") {
        Some(v) => from_value(v).map_err(|e| e.prefixed("/sweep"))?,
        None => return Err(ValidationErrors::single("/sweep", "missing field `sweep`")),
    };
    sweep.validate()?;
    let mut point = obj.clone();
    point.remove("of");
    point.remove("sweep");
    point.insert("kind".into(), Value::String(of.clone()));
    let point = Value::Object(point);
    let target = sweep.target(&point)?;
    // Every grid point must be a valid job; checking the first and last catches range errors of
    // monotone grids without validating ten thousand documents up front (and their costs bound
    // those of the points between when the cost grows with the variable).
    let first = validate_single(&of, &apply(&point, &target, sweep.values[0]))?;
    let last = validate_single(
        &of,
        &apply(&point, &target, sweep.values[sweep.values.len() - 1]),
    )?;
    Ok(SweepPlan {
        of,
        point,
        target,
        values: sweep.values,
        variable: sweep.variable,
        point_cost: first.max(last),
    })
}

/// Run a sweep. Each grid point is one stored iteration, with the index of the next point as its
/// resume state. A resumed sweep recomputes the points already stored (they are deterministic)
/// for its final result, without reporting them again.
fn run_sweep(
    spec: &Value,
    resume: Option<ResumeFrom>,
    observer: &mut dyn JobObserver,
) -> Result<Value, JobError> {
    let plan = sweep_plan(spec)?;
    let cancel = observer.cancel_flag();
    let first_new = resume.map(|r| r.iteration + 1).unwrap_or(0);
    let n = plan.values.len();
    let mut points = Vec::with_capacity(n);
    for (i, &value) in plan.values.iter().enumerate() {
        if observer.is_cancelled() {
            return Err(JobError::Cancelled);
        }
        let doc = apply(&plan.point, &plan.target, value);
        let result = run_single(&plan.of, &doc, &cancel)?;
        let record = json!({
            "iteration": i,
            "variable": plan.variable,
            "value": crate::json::num(value),
            "result": result,
        });
        if (i as u64) >= first_new {
            observer.on_iteration(i as u64, &record, &json!({ "next_index": i + 1 }))?;
        }
        observer.on_progress(
            (i + 1) as f64 / n as f64,
            &format!("{} = {value}", plan.variable),
        );
        points.push(json!({ "value": crate::json::num(value), "result": result }));
    }
    Ok(json!({ "of": plan.of, "variable": plan.variable, "points": points }))
}

/// Validate one non-sweep job document and estimate its cost.
fn validate_single(kind: &str, spec: &Value) -> Result<JobCost, ValidationErrors> {
    match kind {
        "section" => {
            let (spar, derivatives) = section_job(spec)?;
            let n_vars = spar
                .get("design_variables")
                .and_then(Value::as_object)
                .map_or(0, |m| m.len());
            Ok(cost::section(n_vars, derivatives))
        }
        "modes" => {
            let p = modes::plan(spec)?;
            Ok(cost::modes(cost::ModesSize {
                n_elements: p.n_elements(),
                n_modes: p.n_modes(),
                shape_stations: p.shape_stations(),
                fan_speeds: p.fan_speeds(),
            }))
        }
        "analysis" => {
            let (job, case, _) = crate::spec::analysis::case_from_job(spec)?;
            Ok(cost::analysis(crate::spec::analysis::analysis_size(
                &job, &case,
            )))
        }
        "optimization" => Ok(cost::optimization(crate::optimization::plan(spec)?.size())),
        other => Err(ValidationErrors::single(
            "/kind",
            format!("job kind `{other}` is not available in this build yet"),
        )),
    }
}

/// Run one non-sweep job document.
fn run_single(
    kind: &str,
    spec: &Value,
    cancel: &crate::cancel::CancelFlag,
) -> Result<Value, JobError> {
    match kind {
        "section" => {
            let (spar, derivatives) = section_job(spec)?;
            Ok(crate::section::evaluate_json(&spar, derivatives)
                .map_err(|e| e.prefixed("/spar"))?)
        }
        "modes" => Ok(modes::run(modes::plan(spec)?, cancel)?),
        "analysis" => crate::analysis::run_analysis_job(spec, cancel),
        other => Err(JobError::Invalid(ValidationErrors::single(
            "/kind",
            format!("job kind `{other}` is not available in this build yet"),
        ))),
    }
}

/// The `section` job: `{"kind": "section", "spar": {…}, "derivatives": false}`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SectionJob {
    #[allow(dead_code)]
    kind: String,
    spar: Value,
    #[serde(default)]
    derivatives: bool,
}

fn section_job(spec: &Value) -> Result<(Value, bool), ValidationErrors> {
    let job: SectionJob = from_value(spec)?;
    // Validate the spar now so a bad document is rejected before it is queued.
    crate::section::evaluate_json(&job.spar, false).map_err(|e| e.prefixed("/spar"))?;
    Ok((job.spar, job.derivatives))
}
