//! Observers and resumable state (argmin's observer/checkpoint shape; DESIGN.md §3.6).
//!
//! The optimizer calls [`Observer::on_iteration`] after every cycle with the cycle's
//! [`IterationRecord`] and the [`OptimizerState`] from which [`super::resume`] continues with
//! exactly the iterations an uninterrupted run would have produced (the state carries the
//! evaluation at the current design, so resuming costs no extra evaluation).

use super::problem::{DesignSpace, Evaluation};
use super::record::IterationRecord;
use super::sao::SaoSettings;
use super::termination::Termination;
use serde::{Deserialize, Serialize};

/// Returned by an observer to stop the run; the run ends as [`Termination::Cancelled`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("observer asked to stop: {reason}")]
pub struct ObserverStop {
    pub reason: String,
}

/// Receives every iteration with the method's resumable state `S` ([`OptimizerState`] for the
/// paper's SAO, [`super::sqp::SqpState`] for SQP). Implemented by the job layer (storage,
/// events) and by tests.
pub trait Observer<S = OptimizerState> {
    fn on_iteration(&mut self, record: &IterationRecord, state: &S) -> Result<(), ObserverStop>;
}

/// An observer that does nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl<S> Observer<S> for NoObserver {
    fn on_iteration(&mut self, _: &IterationRecord, _: &S) -> Result<(), ObserverStop> {
        Ok(())
    }
}

impl<S, F> Observer<S> for F
where
    F: FnMut(&IterationRecord, &S) -> Result<(), ObserverStop>,
{
    fn on_iteration(&mut self, r: &IterationRecord, s: &S) -> Result<(), ObserverStop> {
        self(r, s)
    }
}

/// Everything needed to continue after a saved cycle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimizerState {
    pub settings: SaoSettings,
    pub space: DesignSpace,
    /// Cycles completed (0 = only the starting design evaluated).
    pub cycle: usize,
    /// Current (accepted) design.
    pub x: Vec<f64>,
    /// True evaluation at `x`.
    pub evaluation: Evaluation,
    /// Consecutive cycles with |ΔJ|/|J| below the stop tolerance.
    pub small_changes: usize,
    /// True-problem evaluations so far.
    pub evaluations: u64,
    /// Set once the run has ended; resuming a finished state returns at once.
    pub finished: Option<Termination>,
    /// Why it ended (with `finished`).
    #[serde(default)]
    pub message: Option<String>,
}
