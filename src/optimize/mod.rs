//! Constrained optimizer: sequential approximate optimization (SAO) with move limits around a
//! method-of-feasible-directions (MFD) core (PHYSICS.md §10).
//!
//! The problem solved is (§10.1)
//!
//! ```text
//!     minimize J(D)   subject to   g_j(D) ≤ 0 (normalized, §10.2),   D_L ≤ D ≤ D_U
//! ```
//!
//! * [`problem`]: the [`Problem`] trait (one full evaluation: J, g, exact gradients), the
//!   [`DesignSpace`] (names and side constraints) and an evaluation counter.
//! * [`mfd`]: Zoutendijk's method of feasible directions in its CONMIN variant (§10.4), with
//!   [`direction`] (the (S, β) direction-finding subproblem, solved exactly through its dual,
//!   a non-negative least-squares problem, [`nnls`]) and [`line_search`].
//! * [`move_limits`] and [`sao`]: the paper's outer cycle (§10.3): linear Taylor models of J and
//!   g, move limits Δ_i = 15°·0.9^(i−1), MFD on the approximate problem, the acceptance rule
//!   and the stop rule.
//! * [`constraints`]: the normalized constraint forms of §10.2 with derivatives.
//! * [`sqp`]: trust-region SQP (Fletcher's Sℓ1QP) with a damped-BFGS Lagrangian Hessian, its
//!   QP subproblems solved by Clarabel ([`qp`]); the paper's move limits are its trust region.
//! * [`kkt`]: the Kuhn–Tucker conditions of the true problem, checked with NNLS multipliers at
//!   termination: a run says `converged` only when they hold.
//! * [`record`], [`observer`], [`termination`]: one [`IterationRecord`] per cycle, an observer
//!   that receives it with the resumable [`OptimizerState`], a cancel flag, and termination
//!   reasons as values.
//!
//! The core is pure and synchronous: no I/O, no clock (elapsed time comes from an injected
//! `fn() -> f64`), no threads. Nothing here depends on the other pipeline stages; the
//! integrator implements [`Problem`] with the aeroelastic analysis.

pub mod constraints;
pub mod direction;
pub mod kkt;
pub mod line_search;
pub mod mfd;
pub mod move_limits;
pub mod nnls;
pub mod observer;
pub mod problem;
pub mod qp;
pub mod record;
pub mod sao;
pub mod sqp;
pub mod termination;

pub use kkt::{KktReport, KktSettings};
pub use mfd::{minimize as mfd_minimize, MfdInfo, MfdIteration, MfdResult, MfdSettings};
pub use move_limits::move_limit;
pub use observer::{NoObserver, Observer, ObserverStop, OptimizerState};
pub use problem::{Counted, DesignSpace, Evaluation, Problem, ProblemError};
pub use record::IterationRecord;
pub use sao::{resume, run, RunOptions, SaoResult, SaoSettings};
pub use sqp::{SqpResult, SqpSettings, SqpState};
pub use termination::Termination;

/// Everything that can stop the optimizer with an error (as opposed to a [`Termination`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OptimizeError {
    /// The user's problem failed to evaluate.
    #[error("problem evaluation failed: {0}")]
    Problem(#[from] ProblemError),
    /// A setting is out of its valid range.
    #[error("invalid optimizer setting `{field}`: {message}")]
    InvalidSettings {
        field: &'static str,
        message: String,
    },
    /// The design space, the starting point or an evaluation have inconsistent sizes.
    #[error("dimension mismatch in {what}: expected {expected}, got {got}")]
    DimensionMismatch {
        what: String,
        expected: usize,
        got: usize,
    },
    /// An evaluation returned NaN or ±∞.
    #[error("non-finite value in {what}")]
    NonFinite { what: String },
    /// A resume state does not fit the problem it is resumed with.
    #[error("invalid resume state: {0}")]
    InvalidState(String),
}
