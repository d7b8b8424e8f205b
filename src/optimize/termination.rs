//! Termination reasons as values (argmin's `TerminationReason` shape; DESIGN.md §3.3 status).

use serde::{Deserialize, Serialize};

/// Why an optimization run stopped. Serialized in snake_case: `converged`, `stalled`,
/// `iteration_limit`, `infeasible`, `cancelled`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// The Kuhn–Tucker conditions of the true problem hold at a feasible design, within the
    /// stated tolerance ([`super::kkt`]).
    Converged,
    /// The method stopped at a feasible design that does not satisfy the Kuhn–Tucker
    /// conditions (no acceptable step, or the paper's |ΔJ|/J stop rule fired early).
    Stalled,
    /// The iteration (cycle) limit was reached at a feasible design.
    IterationLimit,
    /// The run stopped (limit or no progress) with at least one constraint violated.
    Infeasible,
    /// The cancel flag was raised or the observer asked to stop.
    Cancelled,
}

impl Termination {
    /// The serialized name, e.g. `"iteration_limit"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Termination::Converged => "converged",
            Termination::Stalled => "stalled",
            Termination::IterationLimit => "iteration_limit",
            Termination::Infeasible => "infeasible",
            Termination::Cancelled => "cancelled",
        }
    }
}
