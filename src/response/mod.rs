//! Periodic blade response (PHYSICS.md §5).
//!
//! * [`fet`]: finite element in time for M p̈ = F(ψ, p, ṗ) with constant M — Hamilton's weak
//!   form ∫ δyᵀ [F; M ṗ] dψ = 0 over one period, quartic Lagrange elements with wrap-around
//!   periodicity, full Newton with the system's exact tangents, implicit sensitivities (§5.2–§5.4,
//!   §9.3);
//! * [`fet_factor`]: the FET Jacobian factored by condensing each element's interior nodes;
//! * [`harmonic`]: harmonic balance by collocation on the same [`PeriodicSystem`] (§5.5), the
//!   independent cross-check;
//! * [`rotor`]: the modal reduction of the blade (§5.1) that turns the FE model and the strip
//!   loads into a [`PeriodicSystem`];
//! * [`pitch`]: the modal stiffness as a function of the control pitch;
//! * [`moderate`]: the optional moderate-deflection (Hodges–Dowell) terms (§3.7);
//! * [`moderate_tensor`]: their state-linear tangents summed over the span once per design.

pub mod fet;
pub mod fet_factor;
pub mod harmonic;
pub mod moderate;
pub mod moderate_tensor;
pub mod pitch;
pub mod rotor;

pub use fet::{
    solve, solve_from, FetError, FetInfo, FetSettings, FetSolution, ForceEval, PeriodicSystem,
};
pub use harmonic::{solve_harmonic, HarmonicSettings, HarmonicSolution};
