//! One [`IterationRecord`] per SAO cycle (DESIGN.md §3.3 `iterations`): the design (named),
//! objective, named constraints, gradients, move limits, active set, step, evaluations so
//! far, wall time and status. Serializable; all numbers finite (evaluations are validated).

use super::termination::Termination;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Lower and upper limit of one variable in a cycle (move limits ∩ side constraints).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Limits {
    pub lower: f64,
    pub upper: f64,
}

/// State of the run after the cycle the record describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RecordStatus {
    /// More cycles follow.
    Running,
    Converged,
    Stalled,
    IterationLimit,
    Infeasible,
    Cancelled,
}

impl From<Termination> for RecordStatus {
    fn from(t: Termination) -> Self {
        match t {
            Termination::Converged => RecordStatus::Converged,
            Termination::Stalled => RecordStatus::Stalled,
            Termination::IterationLimit => RecordStatus::IterationLimit,
            Termination::Infeasible => RecordStatus::Infeasible,
            Termination::Cancelled => RecordStatus::Cancelled,
        }
    }
}

/// What the MFD did on the approximate problem of the cycle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ApproximateSolve {
    /// MFD iterations of the accepted (or last) solve.
    pub iterations: usize,
    pub termination: Termination,
    /// Linear-model prediction of J at the new point.
    pub predicted_objective: f64,
    /// Linear-model prediction of max_j g_j at the new point.
    pub predicted_max_constraint: f64,
}

/// One optimization cycle (iteration 0 is the starting design).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationRecord {
    pub iteration: usize,
    /// Design after the cycle, by variable name (e.g. ply angles in degrees).
    pub design: BTreeMap<String, f64>,
    pub objective: f64,
    /// Normalized constraints g ≤ 0 by name.
    pub constraints: BTreeMap<String, f64>,
    pub max_constraint: f64,
    /// ∂J/∂x by variable name.
    pub objective_gradient: BTreeMap<String, f64>,
    /// ∂g/∂x by constraint name, then variable name.
    pub constraint_gradients: BTreeMap<String, BTreeMap<String, f64>>,
    /// Δ_i actually used in the accepted (or last tried) solve, after halvings.
    pub move_limit: Option<f64>,
    /// Per-variable limits of that solve.
    pub move_limits: BTreeMap<String, Limits>,
    /// Constraints with g_j ≥ CT (CONMIN's active-or-violated set) at the design.
    pub active_set: Vec<String>,
    /// Variables on a limit of the cycle box, as `name:lower` / `name:upper`.
    pub active_bounds: Vec<String>,
    /// Design change of the cycle, by variable name (zero when the point was rejected).
    pub step: BTreeMap<String, f64>,
    /// max_i |step_i|.
    pub step_norm: f64,
    /// Whether the cycle's new point was accepted (step 5 of §10.3).
    pub accepted: bool,
    /// How many times Δ_i was halved in this cycle.
    pub halvings: usize,
    pub approximate: Option<ApproximateSolve>,
    /// True-problem evaluations so far (the starting point included).
    pub evaluations: u64,
    /// Elapsed seconds from the caller's clock, when one was supplied.
    pub wall_time_s: Option<f64>,
    pub status: RecordStatus,
    /// The Kuhn–Tucker check of the true problem at the design ([`super::kkt`]): on every SQP
    /// record, on the last record of the paper's method.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kkt: Option<super::kkt::KktReport>,
    /// The start this record belongs to, in a multi-start run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<usize>,
    /// Why the trial point of this iteration could not be evaluated (it was rejected).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub evaluation_error: Option<String>,
}
