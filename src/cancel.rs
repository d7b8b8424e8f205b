//! Cooperative cancellation of a long computation.
//!
//! A job can be cancelled (or its worker shut down, or its lease lost) while one analysis is
//! running; checking only between sweep points or optimizer cycles would let a cancel wait for
//! seconds. The caller hands the pipeline a [`CancelFlag`] (carried by the
//! [`Case`](crate::analysis::Case)), and the stages read it between trim sweeps, before each
//! response solve and around the Floquet analysis, and stop with their `Cancelled` error. A flag
//! is only read here: the core sets nothing and waits for nothing.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Raised by whoever owns the computation; read by the pipeline. The default is never raised.
#[derive(Debug, Clone, Default)]
pub struct CancelFlag {
    flags: Option<Arc<[Arc<AtomicBool>]>>,
}

impl CancelFlag {
    /// A flag nobody can raise (synchronous evaluations, tests).
    pub fn never() -> Self {
        Self::default()
    }

    /// Raised when any of `flags` is (cancel requested, shutdown, lease lost, …).
    pub fn any_of(flags: impl IntoIterator<Item = Arc<AtomicBool>>) -> Self {
        let flags: Vec<_> = flags.into_iter().collect();
        Self {
            flags: (!flags.is_empty()).then(|| flags.into()),
        }
    }

    /// Has the computation been asked to stop?
    pub fn is_raised(&self) -> bool {
        self.flags
            .as_ref()
            .is_some_and(|f| f.iter().any(|b| b.load(Ordering::Relaxed)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flag_is_raised_by_any_of_its_sources() {
        assert!(!CancelFlag::never().is_raised());
        let (a, b) = (
            Arc::new(AtomicBool::new(false)),
            Arc::new(AtomicBool::new(false)),
        );
        let f = CancelFlag::any_of([a.clone(), b.clone()]);
        let copy = f.clone();
        assert!(!f.is_raised());
        b.store(true, Ordering::SeqCst);
        assert!(f.is_raised() && copy.is_raised());
        assert!(!CancelFlag::any_of([]).is_raised());
    }
}
